"""unitree_bridge's safety state machine (fly_g1_sim.unitree.safety): every transition and refusal, the
commands of each mode, clamping and caps; and the LowCmd it becomes (slots, mode_machine, CRC)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fly_g1_sim.unitree import crc, messages
from fly_g1_sim.unitree.safety import Mode, SafetyCore, SafetySettings

N = 29
UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])


def tilted(rad: float) -> np.ndarray:
    return np.array([math.cos(rad / 2), math.sin(rad / 2), 0.0, 0.0])  # roll by rad


def settings(**over) -> SafetySettings:
    base = dict(
        state_timeout=0.1, stale_after=0.1, ramp_time=2.0, tilt_limit=0.8,
        q_low=np.full(N, -1.0), q_high=np.full(N, 1.0), margin=0.5,
        kp=np.full(N, 100.0), kd=np.full(N, 5.0), kp_cap=np.full(N, 150.0), kd_cap=np.full(N, 7.5),
        damping_kd=np.full(N, 4.0), spawn_q=np.full(N, 0.2), lockstep=False,
    )  # fmt: skip
    base.update(over)
    return SafetySettings(**base)


def live(core: SafetyCore, t: float = 0.0, q=None, quat=UPRIGHT) -> float:
    """Two LowStates with advancing ticks at t and t + 0.002; returns the later time."""
    q = np.zeros(N) if q is None else q
    core.on_state(t, 100, q, quat, 7)
    core.on_state(t + 0.002, 102, q, quat, 7)
    return t + 0.002


def in_policy(core: SafetyCore) -> float:
    t = live(core)
    assert core.start(t)[0]
    t += 2.0
    core.on_state(t, 2102, np.zeros(N), UPRIGHT, 7)
    core.on_targets(t, np.zeros(N))
    core.update(t)
    assert core.mode is Mode.POLICY
    return t


def test_waits_for_an_advancing_tick_and_sends_nothing():
    core = SafetyCore(settings())
    assert core.command(0.0) is None
    core.on_state(0.0, 100, np.zeros(N), UPRIGHT, 7)
    core.on_state(0.01, 100, np.zeros(N), UPRIGHT, 7)  # same tick: not live
    assert core.mode is Mode.WAIT and core.command(0.01) is None
    core.on_state(0.02, 101, np.zeros(N), UPRIGHT, 7)
    assert core.mode is Mode.DAMPING
    assert [tr.target for tr in core.drain()] == [Mode.DAMPING]


def test_damping_command_is_kp_zero_and_damping_kd():
    core = SafetyCore(settings())
    t = live(core, q=np.full(N, 0.3))
    cmd = core.command(t)
    assert np.all(cmd.kp == 0) and np.all(cmd.kd == 4.0) and np.all(cmd.tau == 0) and np.all(cmd.dq == 0)


def test_start_refused_unless_damping_and_live_and_upright():
    core = SafetyCore(settings())
    assert core.start(0.0) == (False, "start needs mode damping, mode is wait")
    t = live(core, quat=tilted(1.0))
    ok, why = core.start(t)
    assert not ok and "tilted" in why and core.mode is Mode.DAMPING
    core.update(t + 0.2)  # LowState lost
    core.on_state(t + 0.2, 102, np.zeros(N), UPRIGHT, 7)  # same tick: still lost
    ok, why = core.start(t + 0.2)
    assert not ok and "no live LowState" in why


def test_ramp_moves_linearly_to_the_spawn_pose_then_policy():
    core = SafetyCore(settings())
    t = live(core, q=np.full(N, -0.4))
    assert core.start(t)[0] and core.mode is Mode.RAMP
    half = core.command(t + 1.0)
    np.testing.assert_allclose(half.q, np.full(N, -0.1))  # -0.4 + 0.5 (0.2 - -0.4)
    np.testing.assert_array_equal(half.kp, np.full(N, 100.0))
    core.on_state(t + 1.999, 2101, np.full(N, 0.2), UPRIGHT, 7)
    core.update(t + 1.999)
    assert core.mode is Mode.RAMP
    core.on_state(t + 2.0, 2102, np.full(N, 0.2), UPRIGHT, 7)
    core.update(t + 2.0)
    assert core.mode is Mode.POLICY
    np.testing.assert_array_equal(core.command(t + 2.0).q, np.full(N, 0.2))  # no targets yet: hold spawn
    assert [tr.target for tr in core.drain()] == [Mode.DAMPING, Mode.RAMP, Mode.POLICY]


def test_policy_without_targets_goes_stale_to_damping():
    core = SafetyCore(settings(state_timeout=1.0))
    t = in_policy(core)
    core.update(t + 0.099)
    assert core.mode is Mode.POLICY
    core.update(t + 0.101)
    assert core.mode is Mode.DAMPING and "stale policy" in core.drain()[-1].reason


def test_fresh_targets_keep_policy_and_are_clamped_and_capped():
    core = SafetyCore(settings(state_timeout=1.0))
    t = in_policy(core)
    q = np.linspace(-1.4, 1.4, N)  # within limits +- margin
    assert core.on_targets(t + 0.05, q, kp=np.full(N, 500.0), kd=np.full(N, 1.0)) is None
    core.update(t + 0.12)
    cmd = core.command(t + 0.12)
    assert core.mode is Mode.POLICY
    np.testing.assert_array_equal(cmd.q, np.clip(q, -1.0, 1.0))
    np.testing.assert_array_equal(cmd.kp, np.full(N, 150.0))
    np.testing.assert_array_equal(cmd.kd, np.full(N, 1.0))


@pytest.mark.parametrize(
    "q, kp, what",
    [
        (np.r_[np.zeros(N - 1), 1.6], None, "outside"),
        (np.r_[np.zeros(N - 1), np.nan], None, "NaN"),
        (np.zeros(N), np.r_[np.zeros(N - 1), -1.0], "kp"),
        (np.zeros(N - 1), None, "positions"),
    ],
)
def test_bad_targets_drop_policy_to_damping(q, kp, what):
    core = SafetyCore(settings())
    t = in_policy(core)
    problem = core.on_targets(t + 0.01, q, kp=kp)
    assert problem is not None and what in problem
    assert core.mode is Mode.DAMPING and core.faults == 1


def test_bad_targets_are_refused_while_damping_without_a_transition():
    core = SafetyCore(settings())
    live(core)
    core.drain()
    assert core.on_targets(0.01, np.full(N, np.inf)) is not None
    assert core.mode is Mode.DAMPING and core.drain() == []


@pytest.mark.parametrize("during", ["ramp", "policy"])
def test_tilt_beyond_the_limit_drops_to_damping(during):
    core = SafetyCore(settings())
    t = in_policy(core) if during == "policy" else live(core)
    if during == "ramp":
        core.start(t)
    core.on_state(t + 0.01, 500, np.zeros(N), tilted(0.79), 7)
    assert core.mode.value == during
    core.on_state(t + 0.02, 502, np.zeros(N), tilted(0.81), 7)
    assert core.mode is Mode.DAMPING and "tilt" in core.drain()[-1].reason


@pytest.mark.parametrize("during", ["damping", "ramp", "policy"])
def test_stop_goes_to_damping(during):
    core = SafetyCore(settings())
    t = in_policy(core) if during == "policy" else live(core)
    if during == "ramp":
        core.start(t)
    assert core.stop(t + 0.01, "operator stop") == (True, "damping")
    assert core.mode is Mode.DAMPING


def test_stop_while_waiting_is_refused():
    core = SafetyCore(settings())
    assert core.stop(0.0, "Ctrl-C")[0] is False and core.mode is Mode.WAIT


@pytest.mark.parametrize("during", ["ramp", "policy"])
def test_lost_lowstate_drops_to_damping_and_a_new_tick_makes_it_live(during):
    core = SafetyCore(settings())
    t = in_policy(core) if during == "policy" else live(core)
    if during == "ramp":
        core.start(t)
    core.on_targets(t + 0.09, np.zeros(N))
    core.update(t + 0.099)
    assert core.mode.value == during
    core.update(t + 0.15)
    assert core.mode is Mode.DAMPING and not core.live and "LowState lost" in core.drain()[-1].reason
    core.on_state(t + 0.2, 900, np.zeros(N), UPRIGHT, 7)
    assert core.live and core.mode is Mode.DAMPING and core.drain()[-1].reason == "LowState live again"


def test_lockstep_goes_to_policy_at_the_first_state_holding_the_spawn_pose():
    core = SafetyCore(settings(lockstep=True))
    core.on_state(0.0, 0, np.zeros(N), UPRIGHT, 7)
    assert core.mode is Mode.POLICY
    np.testing.assert_array_equal(core.command(0.0).q, np.full(N, 0.2))
    core.update(100.0)  # no timed staleness or loss in lockstep
    assert core.mode is Mode.POLICY
    core.on_state(100.0, 20, np.zeros(N), tilted(0.9), 7)
    assert core.mode is Mode.DAMPING


def test_lowcmd_of_a_command_enables_the_body_copies_mode_machine_and_carries_the_crc():
    core = SafetyCore(settings())
    t = in_policy(core)
    cmd = messages.build_lowcmd(core.command(t), core.mode_machine, tag=0)
    assert cmd.mode_pr == 0 and cmd.mode_machine == 7
    assert cmd.mode[:29].tolist() == [1] * 29 and cmd.mode[29:].tolist() == [0] * 6
    assert np.all(cmd.kp[29:] == 0) and np.all(cmd.q[29:] == 0)
    np.testing.assert_array_equal(cmd.kp[:29], np.full(N, 100.0, dtype=np.float32))
    assert cmd.crc == crc.lowcmd_crc(cmd)
