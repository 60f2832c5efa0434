"""The strict simulated G1 (fly_g1_sim.unitree.strict): it rejects what the robot would reject, accepts
the bridge's commands, and applies tau + kp (q* - q) + kd (dq* - dq) at every substep."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fly_g1_sim.runner import Simulator
from fly_g1_sim.terrain import make_terrain
from fly_g1_sim.unitree import crc, messages, strict
from fly_g1_sim.unitree.safety import MotorTargets

N = 29


def good(mode_machine: int = 5) -> messages.LowCmdFields:
    rng = np.random.default_rng(0)
    t = MotorTargets(rng.normal(size=N) * 0.1, np.zeros(N), np.zeros(N), np.full(N, 50.0), np.full(N, 2.0))
    return messages.build_lowcmd(t, mode_machine)


def resealed(cmd):
    cmd.crc = crc.lowcmd_crc(cmd)
    return cmd


def test_the_bridges_command_is_accepted():
    assert strict.check_lowcmd(good(), 5) is None


def test_wrong_crc_is_rejected():
    cmd = good()
    cmd.crc ^= 1
    assert strict.check_lowcmd(cmd, 5)[0] == "crc"
    cmd = good()
    cmd.q[3] += 1e-3  # changed after the crc was computed
    assert strict.check_lowcmd(cmd, 5)[0] == "crc"


def test_wrong_mode_machine_is_rejected():
    assert strict.check_lowcmd(good(mode_machine=4), 5)[0] == "mode_machine"


def test_unknown_motor_mode_is_rejected():
    cmd = good()
    cmd.mode[2] = 10
    assert strict.check_lowcmd(resealed(cmd), 5)[0] == "mode"


@pytest.mark.parametrize("field", ["q", "dq", "tau", "kp", "kd"])
def test_nan_or_inf_is_rejected(field):
    cmd = good()
    getattr(cmd, field)[7] = np.nan if field != "kd" else np.inf
    assert strict.check_lowcmd(resealed(cmd), 5)[0] == "nan"


@pytest.mark.parametrize("field", ["tau", "kp", "kd"])
def test_a_driven_disabled_motor_is_rejected(field):
    cmd = good()
    cmd.mode[4] = 0
    for f in ("tau", "kp", "kd"):
        getattr(cmd, f)[4] = 0.0
    assert strict.check_lowcmd(resealed(cmd), 5) is None  # disabled and idle: fine
    getattr(cmd, field)[4] = 1.0
    assert strict.check_lowcmd(resealed(cmd), 5)[0] == "disabled_driven"


def test_an_enabled_unused_slot_is_rejected():
    cmd = good()
    cmd.mode[31] = 1
    assert strict.check_lowcmd(resealed(cmd), 5)[0] == "disabled_driven"


def test_pd_law_is_applied_at_the_substep():
    sim = Simulator(make_terrain("flat"))
    rng = np.random.default_rng(1)
    t = MotorTargets(
        sim.sensors().q_sdk + rng.normal(size=N) * 0.05, rng.normal(size=N), rng.normal(size=N) * 3,
        np.full(N, 60.0), np.full(N, 3.0),
    )  # fmt: skip
    cmd = messages.build_lowcmd(t, 5)
    cmd.mode[10] = 0  # one motor disabled (idle)
    cmd.kp[10] = cmd.kd[10] = cmd.tau[10] = 0.0
    terms = strict.pd_terms(resealed(cmd))
    ctrl = strict.apply_pd(sim, terms)
    sim.data.ctrl[:] = ctrl
    q, dq = sim.sensors().q_sdk, sim.sensors().qd_sdk
    mujoco.mj_step(sim.model, sim.data, nstep=1)
    f32 = {n: getattr(cmd, n)[:N].astype(np.float64) for n in ("q", "dq", "tau", "kp", "kd")}
    want = f32["tau"] + f32["kp"] * (f32["q"] - q) + f32["kd"] * (f32["dq"] - dq)
    want[10] = 0.0
    want = np.clip(want, -sim.params.tau_max, sim.params.tau_max)
    np.testing.assert_allclose(sim.data.actuator_force, want, rtol=1e-12, atol=1e-9)
    strict.clear_feedforward(sim)
    assert np.all(sim.model.actuator_biasprm[:, 0] == 0)
