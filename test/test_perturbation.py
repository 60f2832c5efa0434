"""Perturbations of the simulator's episode (fly_g1_sim/perturbation.py): each test checks one invariant."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from fly_g1_sim.controllers_basic import HoldController
from fly_g1_sim.perturbation import Perturbation, perturbation_from_mapping, quat_yaw
from fly_g1_sim.robot import subtree_mass
from fly_g1_sim.runner import ControllerOutput, Observation, Simulator, run_episode
from fly_g1_sim.terrain import make_terrain

CALLS = 40


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator(make_terrain("flat"))


class Recording(HoldController):
    """The hold controller (actions independent of the input), keeping every observation it gets."""

    def reset(self) -> None:
        super().reset()
        self.seen: list[Observation] = []

    def act(self, obs: Observation) -> ControllerOutput:
        self.seen.append(obs)
        return super().act(obs)


def _arrays(rec) -> dict[str, np.ndarray]:
    return {
        f.name: getattr(rec, f.name)
        for f in dataclasses.fields(rec)
        if isinstance(getattr(rec, f.name), np.ndarray)
    }


def _same(a, b) -> None:
    for name, arr in _arrays(a).items():
        assert arr.tobytes() == getattr(b, name).tobytes(), name
    assert a.metrics == b.metrics and a.events == b.events


def test_default_perturbation_leaves_the_episode_bit_identical_also_after_a_perturbed_one(sim) -> None:
    fresh = run_episode(
        HoldController(), "flat", 0.5, 0.05, simulator=Simulator(sim.terrain), max_calls=CALLS
    )
    strong = Perturbation(
        push_impulse=30.0, push_time=0.2, payload_mass=5.0, friction_scale=0.5, motor_strength=0.7,
        obs_noise_std=0.1, obs_latency=1,
    )  # fmt: skip
    run_episode(HoldController(), sim.terrain, 0.5, 0.05, simulator=sim, max_calls=CALLS, perturbation=strong)
    again = run_episode(
        HoldController(), sim.terrain, 0.5, 0.05, simulator=sim, max_calls=CALLS, perturbation=Perturbation()
    )
    _same(fresh, again)


def test_push_changes_the_robots_momentum_by_the_impulse_in_the_heading_frame_at_the_set_call() -> None:
    s = Simulator(make_terrain("flat"))
    yaw, impulse, direction = 0.4, 25.0, math.pi / 2
    p = Perturbation(push_impulse=impulse, push_direction=direction, push_time=0.1, push_duration=0.1)
    s.reset(yaw=yaw, perturbation=p)
    s.model.opt.gravity[:] = 0.0  # floating, no contact: only the push changes the momentum
    s.data.qpos[2] += 1.0
    mujoco.mj_forward(s.model, s.data)
    mass = subtree_mass(s.model)
    pelvis = s.index.pelvis_body
    hold = s.params.hold_targets

    def momentum() -> np.ndarray:
        mujoco.mj_forward(s.model, s.data)  # after mj_step the derived velocities are a substep old
        mujoco.mj_subtreeVel(s.model, s.data)
        return s.data.subtree_linvel[pelvis] * mass

    first, calls = p.push_calls(s.params.policy_hz)
    assert (first, calls) == (5, 5)
    start = momentum()
    for _ in range(first):
        s.step(hold)
    np.testing.assert_allclose(momentum(), start, atol=1e-9)  # nothing before the push's call
    before, heading = momentum(), quat_yaw(s.base_quat())
    assert heading == pytest.approx(yaw, abs=0.01)
    for _ in range(calls):
        s.step(hold)
    assert s.data.ncon == 0
    expected = impulse * np.array([math.cos(heading + direction), math.sin(heading + direction), 0.0])
    np.testing.assert_allclose(momentum() - before, expected, atol=5e-3 * impulse)  # Euler: O(h)
    after = momentum()
    s.step(hold)
    np.testing.assert_allclose(momentum(), after, atol=2e-3 * impulse)  # only the integrator's drift
    assert not s.data.xfrc_applied.any()


def test_payload_adds_its_mass_to_the_torso_and_the_total(sim) -> None:
    sim.reset()
    total, torso = subtree_mass(sim.model), float(sim.model.body("torso_link").mass[0])
    sim.reset(perturbation=Perturbation(payload_mass=7.5))
    assert subtree_mass(sim.model) == pytest.approx(total + 7.5, abs=1e-9)
    assert float(sim.model.body("torso_link").mass[0]) == pytest.approx(torso + 7.5, abs=1e-12)
    sim.reset()
    assert subtree_mass(sim.model) == total


def test_a_payload_at_reset_gives_the_model_compiled_with_that_mass() -> None:
    from fly_g1_sim.robot import build_spec

    terrain = make_terrain("flat")
    spec = build_spec(terrain, None, False)
    spec.body("torso_link").mass += 2.5
    compiled = spec.compile()
    s = Simulator(terrain)
    s.reset(perturbation=Perturbation(payload_mass=2.5))
    for name in dir(compiled):
        value = getattr(compiled, name)
        if not name.startswith("_") and isinstance(value, np.ndarray):
            np.testing.assert_allclose(getattr(s.model, name), value, rtol=1e-9, atol=1e-12, err_msg=name)


def test_friction_scale_multiplies_the_terrain_geoms_friction_only() -> None:
    s = Simulator(make_terrain("upstairs"))
    ground = s.model.geom_bodyid == 0
    nominal = s.model.geom_friction.copy()
    s.reset(perturbation=Perturbation(friction_scale=0.3))
    np.testing.assert_array_equal(s.model.geom_friction[ground], nominal[ground] * 0.3)
    np.testing.assert_array_equal(s.model.geom_friction[~ground], nominal[~ground])
    assert (s.model.geom_priority[ground] > s.model.geom_priority[~ground].max()).all()  # ground's is used
    s.reset()
    np.testing.assert_array_equal(s.model.geom_friction, nominal)


def test_motor_strength_scales_every_servo_torque(sim) -> None:
    rng = np.random.default_rng(3)
    targets = sim.params.hold_targets + rng.normal(0.0, 0.3, 29)

    def torque(strength: float) -> np.ndarray:
        sim.reset(perturbation=Perturbation(motor_strength=strength))
        sim.data.qvel[sim.index.joint_qvel] = rng.normal(0.0, 2.0, 29) if strength == 1.0 else qd
        sim.data.ctrl[:] = targets
        mujoco.mj_forward(sim.model, sim.data)
        return sim.data.actuator_force.copy()

    qd = None
    nominal = torque(1.0)
    qd = sim.data.qvel[sim.index.joint_qvel].copy()
    assert (np.abs(nominal) >= sim.params.tau_max - 1e-9).any()  # some saturate: the limit scales too
    np.testing.assert_allclose(torque(0.6), 0.6 * nominal, rtol=1e-12, atol=1e-9)
    sim.set_gains()  # what sim_node does at a reset: keeps the strength
    np.testing.assert_allclose(sim.model.actuator_gainprm[:, 0], 0.6 * sim.params.kp)


def test_latency_one_gives_the_controller_the_previous_calls_observation(sim) -> None:
    plain, late = Recording(), Recording()
    run_episode(plain, "flat", 0.5, simulator=sim, max_calls=CALLS)
    run_episode(late, "flat", 0.5, simulator=sim, max_calls=CALLS, perturbation=Perturbation(obs_latency=1))
    sensed = slice(0, 67)  # gravity, angular velocity, command, joint positions and velocities
    np.testing.assert_array_equal(late.seen[0].p, plain.seen[0].p)
    for t in range(1, CALLS):
        a, b = late.seen[t], plain.seen[t - 1]
        assert a.p[sensed].tobytes() == b.p[sensed].tobytes(), t
        assert a.q_sdk.tobytes() == b.q_sdk.tobytes() and a.base_pos.tobytes() == b.base_pos.tobytes()
        assert a.step == t and a.time == plain.seen[t].time


def test_noise_is_reproducible_per_seed_differs_across_seeds_and_has_its_std(sim) -> None:
    sigma = 0.05

    def observations(seed: int | None, noise: float = sigma) -> np.ndarray:
        p = Perturbation(obs_noise_std=noise)
        return run_episode(
            HoldController(), "flat", 0.5, simulator=sim, max_calls=CALLS, perturbation=p, seed=seed
        ).observation

    clean = observations(None, 0.0)
    a, b, c = observations(1), observations(1), observations(2)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)
    delta = a - clean
    np.testing.assert_array_equal(delta[:, 6:9], 0.0)  # the command is not sensed
    np.testing.assert_array_equal(delta[:, 67:], 0.0)  # nor the previous action
    for block in (slice(3, 6), slice(9, 38), slice(38, 67)):  # p units: sigma on each sensed entry
        assert np.std(delta[:, block]) == pytest.approx(sigma, rel=0.15)
    assert np.std(delta[:, 0:3]) == pytest.approx(sigma, rel=0.5)  # gravity direction: ~sigma


@pytest.mark.parametrize(
    ("values", "text"),
    [
        ({"friction_scale": 0.0}, "'friction_scale' must be in (0.0"),
        ({"motor_strength": -1.0}, "'motor_strength' must be in (0.0"),
        ({"payload_mass": -2.0}, "'payload_mass' must be in [0.0"),
        ({"obs_latency": 2}, "'obs_latency' must be in [0, 1]"),
        ({"obs_latency": 0.5}, "'obs_latency' must be an integer"),
        ({"obs_noise_std": float("nan")}, "'obs_noise_std' must be finite"),
        ({"push_impulse": "10"}, "'push_impulse' must be a number"),
    ],
)
def test_bad_values_are_refused_naming_the_parameter(values: dict, text: str) -> None:
    with pytest.raises(ValueError) as info:
        perturbation_from_mapping(values)
    assert text in str(info.value)


def test_sim_node_parameters_build_the_perturbation_and_bad_ones_are_refused() -> None:
    from fly_g1_sim.node_config import node_defaults

    params = node_defaults("sim", "sim_node")
    assert perturbation_from_mapping(params).is_none  # the shipped defaults change nothing
    assert perturbation_from_mapping({**params, "payload_mass": 3.0}).payload_mass == 3.0
    with pytest.raises(ValueError, match="'friction_scale' must be in"):
        perturbation_from_mapping({**params, "friction_scale": -0.5})  # what SimNode.__init__ calls


def test_lockstep_core_applies_its_perturbation_at_every_reset_and_announces_it() -> None:
    from fly_g1_sim.episode import load_protocol
    from fly_g1_sim.lockstep import LockstepCore

    class Out:
        def __init__(self) -> None:
            self.events: list[str] = []

        def observation(self) -> None: ...

        def event(self, kind, reason: str) -> None:
            self.events.append(reason)

        def command(self, speed: float) -> None: ...

        def terrain(self) -> None: ...

    s, out = Simulator(make_terrain("flat")), Out()
    p = Perturbation(payload_mass=4.0, obs_noise_std=0.1)
    core = LockstepCore(
        s, load_protocol(), out, lockstep=True, max_steps=0, end_on_termination=True, paused=True,
        perturbation=p,
    )  # fmt: skip
    mass = subtree_mass(Simulator(make_terrain("flat")).model)
    for _ in range(2):
        core.reset(make_terrain("flat"), 0.5, 0.0, 7)
        assert s.perturbation == p and subtree_mass(s.model) == pytest.approx(mass + 4.0)
        assert "perturbation: payload_mass=4.0 obs_noise_std=0.1" in out.events[-1]
        assert not np.array_equal(s.sensed().reading.q_sdk, s.sensors().q_sdk)  # what /joint_states carries
