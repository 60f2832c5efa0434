"""R1's stairs pieces: the distance curriculum, fixed terrain weights, the swing-clearance term, the
noise floor on named joints, per-terrain physics, and a distance-curriculum run that resumes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from fly_g1_policy.rl.curriculum import Curriculum, EnvLevels
from fly_g1_policy.rl.rewards import StepQuantities, swing_clearance
from fly_g1_policy.schemas import DistanceLevels, RLConfig
from fly_g1_sim import joints
from fly_g1_sim.config import load_config, merge_config
from fly_g1_sim.typed_config import build, replace


def rl_config(name: str = "rl_smoke", **changes: object) -> RLConfig:
    """``config/<name>.yaml`` with ``changes`` merged over it, as an RLConfig."""
    return build(RLConfig, merge_config(load_config(name), changes), f"config/{name}.yaml")


TERRAINS = replace(
    rl_config().curriculum, terrains=["flat", "upstairs"], levels=[0.5, 1.0, 1.5],
    distance=DistanceLevels(promote_distance=2.4, demote_fraction=0.5),
)  # fmt: skip


def _levels(start: dict[str, int] | None = None) -> EnvLevels:
    return EnvLevels(TERRAINS, (1, 2), start or {"flat": 0, "upstairs": 0}, 0.7, 12.0, seed=0)


def test_env_levels_start_at_or_below_the_given_level() -> None:
    table = EnvLevels(TERRAINS, (2, 50), {"flat": 0, "upstairs": 1}, 0.7, 12.0, seed=0).table
    assert set(np.unique(table[:, :, 0])) == {0} and set(np.unique(table[:, :, 1])) == {0, 1}


def test_env_levels_promote_after_the_distance_and_demote_under_half_the_command() -> None:
    lv = _levels()
    assert lv.report(0, 0, "upstairs", 0, progress_m=2.5, speed=0.8) == 1  # 2.4 m walked
    assert lv.levels_of(0, 0) == {"flat": 0, "upstairs": 1} and lv.levels_of(0, 1)["upstairs"] == 0
    assert lv.report(0, 0, "upstairs", 1, progress_m=1.7, speed=0.2) == 1  # 0.7 * 0.2 * 12 = 1.68 m
    assert lv.report(0, 0, "upstairs", 2, progress_m=1.0, speed=0.8) == -1  # under half of 9.6 m
    assert lv.report(0, 0, "upstairs", 1, progress_m=2.0, speed=0.3) == 0  # 1.8 m <= 2.0 m < 2.4 m


def test_env_levels_ignore_an_episode_from_a_level_the_env_has_left() -> None:
    lv = _levels()
    assert lv.report(0, 1, "flat", 2, progress_m=9.0, speed=0.5) == 0
    assert lv.levels_of(0, 1)["flat"] == 0


def test_env_levels_send_an_env_past_the_top_to_a_random_level() -> None:
    lv = _levels()
    seen = set()
    for _ in range(60):
        lv.table[0, 0, 1] = 2
        lv.report(0, 0, "upstairs", 2, progress_m=3.0, speed=0.5)
        seen.add(lv.levels_of(0, 0)["upstairs"])
    assert seen == {0, 1, 2}


def test_env_levels_state_round_trips_with_its_random_stream() -> None:
    a = _levels({"flat": 2, "upstairs": 2})
    b = _levels()
    b.load(a.state())
    assert np.array_equal(a.table, b.table)
    for lv in (a, b):
        lv.table[0, 0, 1] = 2
        lv.report(0, 0, "upstairs", 2, progress_m=3.0, speed=0.5)
    assert np.array_equal(a.table, b.table)


def test_fixed_curriculum_weights_are_normalised_and_must_name_every_terrain() -> None:
    cfg = replace(rl_config().curriculum, weights={"flat": 1.0, "upstairs": 3.0})
    assert np.allclose(Curriculum(cfg).weights(), [0.25, 0.75])
    with pytest.raises(ValueError, match="weights"):
        Curriculum(replace(cfg, weights={"flat": 1.0}))


def test_swing_clearance_charges_a_swinging_foot_below_its_target_only() -> None:
    base = dict(v_heading=np.zeros(3), w_body=np.zeros(3), gravity_body=np.array([0, 0, -1.0]),
                command=np.zeros(3), torques=np.zeros(29), action15=np.zeros(15), prev_action15=np.zeros(15),
                terminated=False)  # fmt: skip
    q = StepQuantities(**base, foot_clearance=np.array([0.01, 0.01]), swing_weight=np.array([1.0, 0.0]))
    assert swing_clearance(q, 0.05) == pytest.approx(0.04)  # the stance foot (weight 0) costs nothing
    q = StepQuantities(**base, foot_clearance=np.array([0.08, np.nan]), swing_weight=np.array([1.0, 0.5]))
    assert swing_clearance(q, 0.05) == 0.0  # above the target, or outside the height-query domain


def test_noise_floor_raises_only_the_named_joints() -> None:
    from fly_g1_policy.rl.networks import Critic, WalkerActor
    from fly_g1_policy.rl.ppo import ACTING, PPO

    cfg = replace(
        rl_config("rl").ppo, init_noise_std=0.1, min_noise_std=0.05, min_noise_std_joints={"knee": 0.3}
    )
    ppo = PPO(WalkerActor(4), Critic(108, torch.zeros(100), torch.ones(100)), cfg)
    ppo.apply_noise_floor()
    names = [joints.SDK_JOINT_NAMES[i] for i in ACTING.tolist()]
    std = ppo.log_std.detach().exp().numpy()
    for n, s in zip(names, std, strict=True):
        assert s == pytest.approx(0.3 if "knee" in n else 0.1, rel=1e-6), n
    ppo.cfg = replace(cfg, min_noise_std_joints={"elbow": 0.3})
    with pytest.raises(ValueError, match="elbow"):
        ppo.apply_noise_floor()


def test_per_terrain_physics_applies_outside_the_contract_envs() -> None:
    from fly_g1_policy.rl.env import TerrainEnv, env_physics
    from fly_g1_sim.robot import robot_params

    cfg = rl_config(physics={"per_terrain": {"upstairs": {"timestep": 0.0025, "substeps": 8}}})
    physics, cache = env_physics(cfg)  # env 0 at the contract, env 1 at 5 ms x 4
    got = {}
    for i, p in enumerate(physics):
        env = TerrainEnv(cfg, np.random.default_rng(i), cache, p)
        for name in ("flat", "upstairs"):
            env.reset([name], np.ones(1), {name: 0}, [0.5])
            env.step(np.zeros(29))
            got[i, name] = (env.sim.params.timestep, env.sim.params.substeps, env.contract_physics)
    contract = robot_params()
    assert got[0, "upstairs"] == (contract.timestep, contract.substeps, True)
    assert got[1, "upstairs"] == (0.0025, 8, False) and got[1, "flat"] == (0.005, 4, False)
    cfg = rl_config(physics={"per_terrain": {"upstairs": {"timestep": 0.0025, "substeps": 4}}})
    with pytest.raises(ValueError, match="per_terrain"):
        TerrainEnv(cfg, np.random.default_rng(0), cache, physics[1])


@pytest.mark.slow
def test_a_distance_curriculum_run_moves_env_levels_and_resumes(tmp_path: Path) -> None:
    from fly_g1_policy.rl.run import RLTrainer

    variant = {"base": "rl_smoke", "curriculum": {"mode": "distance", "weights": {"flat": 1, "upstairs": 1},
               "distance": {"promote_distance": 0.05, "demote_fraction": 0.0}},
               "rewards": {"swing_clearance": {"weight": -1.0, "params": {"target": 0.05}}},
               "feet": {"swing_phase_offset": 2.0}}  # fmt: skip
    path = tmp_path / "variant.yaml"
    path.write_text(yaml.safe_dump(variant))
    first = RLTrainer(str(path), tmp_path / "run", iterations=3)
    assert first.env_levels is not None and not first.env_levels.table.any()
    first.train(progress=False)
    assert first.env_levels.table.any()  # 5 cm of progress promotes
    resumed = RLTrainer(str(path), tmp_path / "run")
    assert resumed.resumed and np.array_equal(resumed.env_levels.table, first.env_levels.table)
    assert "mean_level_upstairs" in resumed.log[-1]


def _rollout(batched: bool, calls: int = 45) -> tuple[np.ndarray, np.ndarray, list]:
    """Three smoke envs over ``calls`` calls of fixed random actions, stepped together or one by one."""
    from fly_g1_policy.rl.env import TerrainEnv, TerrainEnvs, env_physics

    cfg = rl_config(envs_per_worker=3)
    physics, cache = env_physics(cfg)
    envs = [TerrainEnv(cfg, np.random.default_rng([4, i]), cache, p) for i, p in enumerate(physics)]
    cur = Curriculum(cfg.curriculum)
    for e in envs:
        e.reset(cur.terrains, cur.weights(), cur.level, cur.levels)
    actions = np.random.default_rng(9).normal(0.0, 0.3, (calls, 3, 29))
    obs, rew, ends = [], [], []
    groups = [TerrainEnvs(envs)] if batched else [TerrainEnvs([e]) for e in envs]
    for t in range(calls):
        o = [g.observe()[1] for g in groups]
        starts = (0,) if batched else (0, 1, 2)
        steps = [g.step(actions[t, k : k + len(g.envs)]) for k, g in zip(starts, groups, strict=True)]
        obs.append(np.concatenate(o))
        rew.append(np.concatenate([s[0] for s in steps]))
        outs = [o for s in steps for o in s[3]]
        for i, out in enumerate(outs):
            if out is not None:
                ends.append((t, i, out.terminated, round(out.progress_m, 9)))
                envs[i].reset(cur.terrains, cur.weights(), cur.level, cur.levels)
    return np.array(obs), np.array(rew), ends


def test_envs_stepped_together_give_what_each_gives_alone() -> None:
    obs_b, rew_b, ends_b = _rollout(batched=True)
    obs_a, rew_a, ends_a = _rollout(batched=False)
    assert ends_b == ends_a and len(ends_b) >= 3  # episodes of 20 calls end and reset inside the run
    np.testing.assert_allclose(obs_b, obs_a, rtol=0, atol=1e-6)
    np.testing.assert_allclose(rew_b, rew_a, rtol=0, atol=1e-9)
