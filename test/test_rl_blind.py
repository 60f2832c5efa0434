"""The blind teacher's pieces: a residual actor that reads no terrain, the phase-based swing-height term,
the force-based stumble term, the shin-contact count, and the blind config's env stepping with them."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.rl.feet import Feet, shin_contacts, side_forces
from fly_g1_policy.rl.networks import WalkerActor, export_onnx
from fly_g1_policy.rl.residual import ResidualActor, build_actor
from fly_g1_policy.rl.rewards import feet_stumble_force, feet_swing_height, shin_contact
from fly_g1_policy.schemas import RLResidual
from fly_g1_sim.config import ConfigError
from fly_g1_sim.runner import Simulator
from fly_g1_sim.terrain import make_terrain
from fly_g1_sim.typed_config import build, load
from test_support.step_quantities import quantities

BLIND = {"hidden": [16, 8], "activation": "elu", "scale": 1.0, "blind": True}


def _base(seed: int = 0) -> WalkerActor:
    """A base with random weights on every input, scan columns included."""
    torch.manual_seed(seed)
    base = WalkerActor(187)
    with torch.no_grad():
        base.obs_mean.uniform_(-1.0, 1.0)
        base.obs_std.uniform_(0.5, 2.0)
        for p in base.body[0].parameters():
            p.normal_(0.0, 0.1)
    return base


def _blind_actor() -> ResidualActor:
    actor = build_actor(build(RLResidual, BLIND, "test", "residual"), HeightScan(), _base())
    with torch.no_grad():
        for p in actor.mlp.parameters():
            p.normal_(0.0, 0.5)
    return actor


def _two_scans(seed: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    """Two input batches with the same walker entries and different height scans."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(16, 287)).astype(np.float32)
    y = x.copy()
    y[:, 100:] = rng.normal(size=(16, 187))
    return torch.from_numpy(x), torch.from_numpy(y)


def test_a_blind_actor_gives_the_same_action_whatever_the_scan() -> None:
    actor = _blind_actor()
    x, y = _two_scans()
    assert torch.equal(actor(x), actor(y))
    sighted = ResidualActor(actor.base, (16, 8), 1.0)
    assert not torch.equal(sighted(x), sighted(y))  # the base itself reads the scan


def test_a_blind_actor_exported_to_onnx_ignores_the_scan(tmp_path: Path) -> None:
    from fly_g1_policy.reference import onnx_session

    export_onnx(_blind_actor(), tmp_path / "blind.onnx", {}, ("obs", "action"))
    sess = onnx_session(tmp_path / "blind.onnx", 1)
    x, y = (t.numpy() for t in _two_scans())
    for a, b in zip(x, y, strict=True):
        assert np.array_equal(sess.run(None, {"obs": a[None]})[0], sess.run(None, {"obs": b[None]})[0])


def test_a_blind_residual_with_a_gate_is_an_error() -> None:
    spec = build(RLResidual, {**BLIND, "gate": {"step_low": 0.07, "step_high": 0.09}}, "test", "residual")
    with pytest.raises(ConfigError, match="blind"):
        build_actor(spec, HeightScan(), _base())


def test_swing_height_peaks_at_the_phase_apex_and_ignores_stance_feet() -> None:
    def value(clearance: list[float], swing: list[float]) -> float:
        q = quantities(foot_clearance=np.array(clearance), swing_weight=np.array(swing))
        return float(feet_swing_height(q, apex=0.15, sigma=0.05, plateau=1.0))

    assert value([0.15, 0.0], [1.0, 0.0]) == pytest.approx(1.0)  # mid-swing at the apex; stance side: 0
    assert value([0.075, 0.0], [0.5, 0.0]) == pytest.approx(1.0)  # half-way up the profile
    low = value([0.09, 0.0], [1.0, 0.0])  # the pretrained walker's 9 cm swing
    assert low == pytest.approx(np.exp(-((0.06 / 0.05) ** 2)))
    assert value([0.0, 0.0], [0.0, 0.0]) == 0.0
    assert value([np.nan, 0.15], [1.0, 1.0]) == pytest.approx(1.0)  # outside the height domain: 0


def test_a_plateau_asks_for_the_apex_over_more_of_the_swing() -> None:
    early = quantities(foot_clearance=np.array([0.15, 0.0]), swing_weight=np.array([0.3, 0.0]))
    assert feet_swing_height(early, apex=0.15, sigma=0.05, plateau=0.3) == pytest.approx(1.0)
    assert feet_swing_height(early, apex=0.15, sigma=0.05, plateau=1.0) < 0.2


def test_stumble_force_counts_sides_pushed_more_sideways_than_up() -> None:
    tread = np.array([[20.0, 0.0, 170.0], [0.0, 0.0, 0.0]])  # standing; the other foot in the air
    riser = np.array([[20.0, 0.0, 170.0], [-60.0, 10.0, 15.0]])  # a toe against a riser
    assert feet_stumble_force(quantities(foot_force=tread), ratio=2.0) == 0.0
    assert feet_stumble_force(quantities(foot_force=riser), ratio=2.0) == 1.0
    assert shin_contact(quantities(shin_contacts=np.array(3.0))) == 3.0


def _robot(drop_m: float = 0.0) -> tuple[Feet, mujoco.MjData]:
    """The G1 at its spawn on flat ground, the pelvis ``drop_m`` lower (the legs sink into the floor)."""
    sim = Simulator(make_terrain("flat"))
    sim.reset(make_terrain("flat"), speed=0.5, yaw=0.0)
    sim.data.qpos[2] -= drop_m
    mujoco.mj_forward(sim.model, sim.data)
    shins = tuple(load("rl_blind").feet.shin_geoms)
    return Feet(sim.model, sim.index, shins), sim.data


def test_a_standing_robots_feet_carry_its_weight_vertically() -> None:
    feet, data = _robot()
    for _ in range(200):  # settle on the spawn targets
        mujoco.mj_step(feet.model, data)
    f = side_forces([feet], [data])[0]
    weight = float(np.sum(feet.model.body_mass)) * 9.81
    assert f[:, 2].sum() == pytest.approx(weight, rel=0.1)
    assert np.all(np.hypot(f[:, 0], f[:, 1]) < 0.2 * f[:, 2])


def test_shin_contacts_count_shins_in_the_floor_and_not_a_standing_robot() -> None:
    feet, data = _robot()
    assert shin_contacts([feet], [data])[0] == 0
    sunk, sunk_data = _robot(drop_m=0.45)
    assert shin_contacts([sunk], [sunk_data])[0] >= 2


def test_the_blind_config_steps_an_env_with_its_foot_terms() -> None:
    from fly_g1_policy.rl.env import TerrainEnv

    cfg = load("rl_blind")
    env = TerrainEnv(cfg, np.random.default_rng(0))
    names = list(cfg.curriculum.terrains)
    weights = np.array([n == "upstairs" for n in names], dtype=float)
    env.reset(names, weights, dict.fromkeys(names, 4), list(cfg.curriculum.levels))
    rewards = [env.step(np.zeros(29))[0] for _ in range(10)]
    assert np.all(np.isfinite(rewards))


def test_the_swing_terms_need_the_swing_phase_offset() -> None:
    from fly_g1_policy.rl.env import TerrainEnv
    from fly_g1_sim.typed_config import replace

    cfg = load("rl_blind")
    cfg = replace(cfg, feet=replace(cfg.feet, swing_phase_offset=None))
    with pytest.raises(ValueError, match="swing_phase_offset"):
        TerrainEnv(cfg, np.random.default_rng(0))


def test_a_training_gait_period_sets_the_env_clock() -> None:
    from fly_g1_policy.rl.env import TerrainEnv
    from fly_g1_sim.typed_config import replace

    cfg = replace(load("rl_blind"), gait_period_s=0.8)
    env = TerrainEnv(cfg, np.random.default_rng(0))
    names = list(cfg.curriculum.terrains)
    env.reset(names, np.array([n == "flat" for n in names], dtype=float), dict.fromkeys(names, 0),
              list(cfg.curriculum.levels))  # fmt: skip
    before = env.walker.phase.copy()
    env.step(np.zeros(29))
    step = np.angle(np.exp(1j * (env.walker.phase - before)))
    np.testing.assert_allclose(step, 2 * np.pi / (0.8 * 50.0))


def test_an_r1_export_runs_its_clock_at_the_period_in_its_metadata(tmp_path: Path) -> None:
    from fly_g1_policy.r1 import GAIT_PERIOD_KEY, R1Walker

    r1 = load("r1").model
    meta = {"fly_g1_kind": "r1", GAIT_PERIOD_KEY: "0.75"}
    export_onnx(_blind_actor(), tmp_path / "r1.onnx", meta, (r1.input, r1.output))
    assert R1Walker(tmp_path / "r1.onnx").walker.gait_period_s == 0.75
    export_onnx(_blind_actor(), tmp_path / "old.onnx", {"fly_g1_kind": "r1"}, (r1.input, r1.output))
    assert R1Walker(tmp_path / "old.onnx").walker.gait_period_s == load("reference").gait_period_s
