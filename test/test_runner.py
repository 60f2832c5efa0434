"""Runner determinism and exact save/restore."""

import dataclasses

import numpy as np
import pytest

from fly_g1_sim.controllers_basic import HoldController
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.runner import Simulator, run_episode
from fly_g1_sim.terrain import make_terrain


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator(make_terrain("flat"))


def _arrays(rec) -> dict[str, np.ndarray]:
    return {
        f.name: getattr(rec, f.name)
        for f in dataclasses.fields(rec)
        if isinstance(getattr(rec, f.name), np.ndarray)
    }


def test_two_runs_are_bit_identical(sim: Simulator) -> None:
    a = run_episode(HoldController(), sim.terrain, 0.5, 0.05, simulator=sim, max_calls=60)
    b = run_episode(HoldController(), sim.terrain, 0.5, 0.05, simulator=Simulator(sim.terrain), max_calls=60)
    for name, arr in _arrays(a).items():
        assert arr.tobytes() == getattr(b, name).tobytes(), name
    assert a.metrics == b.metrics and a.events == b.events


def test_record_shapes(sim: Simulator) -> None:
    r = run_episode(HoldController(), sim.terrain, 0.3, simulator=sim, max_calls=10)
    assert r.steps == 10 and r.base_pos.shape == (11, 3) and r.q.shape == (11, 29)
    assert r.observation.shape == (10, 82) and r.targets.shape == (10, 29) and r.raw_action.shape == (10, 15)
    assert r.actuator_force.shape == (10, 29) and r.time[1] == pytest.approx(0.02)
    assert r.events[0].kind == EpisodeEvent.RESET


def test_restore_reproduces_continuation(sim: Simulator) -> None:
    sim.reset(speed=0.5)
    rng = np.random.default_rng(0)
    targets = sim.params.default_pose + rng.normal(0, 0.05, (20, 29))
    for t in targets[:5]:
        sim.step(t)
    saved = sim.save_state()
    for t in targets[5:]:
        sim.step(t)
    first = sim.save_state()
    sim.restore_state(saved)
    for t in targets[5:]:
        sim.step(t)
    assert sim.save_state().tobytes() == first.tobytes()


def test_hold_controller_gives_default_targets(sim: Simulator) -> None:
    r = run_episode(HoldController(), sim.terrain, 0.3, simulator=sim, max_calls=2)
    np.testing.assert_array_equal(r.targets[0], sim.params.default_pose)


def test_simulators_of_two_timesteps_can_share_one_compiled_model() -> None:
    """A ModelCache compiled at 5 ms serves a 1 ms x 20 simulator bit-identically to its own model, even
    when a 5 ms simulator steps the same model in between (each sets its timestep before stepping)."""
    from fly_g1_sim.robot import robot_params
    from fly_g1_sim.runner import ModelCache

    contract = robot_params()
    coarse = dataclasses.replace(contract, timestep=0.005, substeps=4)
    terrain = make_terrain("flat")
    cache = ModelCache(coarse, 2)
    shared = Simulator(terrain, contract, cache)
    other = Simulator(terrain, coarse, cache)
    own = Simulator(terrain, contract)
    assert shared.model is other.model and shared.model is not own.model
    targets = contract.default_pose + np.random.default_rng(3).normal(0, 0.05, (15, 29))
    for s in (shared, other, own):
        s.reset(speed=0.5)
    for t in targets:
        shared.step(t)
        other.step(t)
        own.step(t)
    assert shared.save_state().tobytes() == own.save_state().tobytes()
    assert shared.time == pytest.approx(15 * 0.02) and other.time == pytest.approx(15 * 0.02)
