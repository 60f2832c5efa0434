"""The pretrained reference walker as a controller."""

import json

import numpy as np
import pytest

from fly_g1_policy.reference import ReferenceWalker
from fly_g1_sim import joints
from fly_g1_sim.robot import robot_params
from fly_g1_sim.runner import Simulator, run_episode
from fly_g1_sim.terrain import make_terrain


@pytest.fixture(scope="module")
def walker() -> ReferenceWalker:
    return ReferenceWalker()


def test_metadata_matches_robot_config(walker: ReferenceWalker) -> None:
    meta = walker.metadata
    assert tuple(json.loads(meta["dof_names"])) == joints.SDK_JOINT_NAMES
    np.testing.assert_allclose(json.loads(meta["kp"]), robot_params().kp, rtol=0, atol=1e-9)
    np.testing.assert_allclose(json.loads(meta["kd"]), robot_params().kd, rtol=0, atol=1e-9)


def test_phase_advances_and_wraps(walker: ReferenceWalker) -> None:
    walker.reset()
    np.testing.assert_allclose(walker.phase, [0.0, np.pi])
    sim = Simulator(make_terrain("flat"))
    r = run_episode(walker, sim.terrain, 0.5, simulator=sim, max_calls=25)
    assert r.steps == 25
    np.testing.assert_allclose(walker.phase, [np.pi - 2 * np.pi, 0.0], atol=1e-12)  # half a period later
    assert np.all(walker.phase >= -np.pi) and np.all(walker.phase < np.pi)


def test_repeated_inference_is_identical(walker: ReferenceWalker) -> None:
    x = np.random.default_rng(0).normal(0, 1, (1, 100)).astype(np.float32)
    a = walker.session.run(None, {"actor_obs": x})[0]
    b = walker.session.run(None, {"actor_obs": x})[0]
    assert a.tobytes() == b.tobytes()


def test_flat_episode_succeeds(walker: ReferenceWalker) -> None:
    r = run_episode(walker, "flat", 0.5, 0.0)  # full 12 s protocol episode, ~0.6 s wall
    assert r.metrics.termination_type is None and r.steps == 600
    assert r.metrics.success and r.metrics.forward_displacement > 4.2
