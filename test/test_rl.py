"""R1 by PPO: the warm-started actor equals the walker, the height scan's geometry, the curriculum's
moves, GAE, the training env, a smoke run that resumes, and the ONNX export as a controller."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.reference import onnx_session, reference_model_file
from fly_g1_policy.rl.curriculum import Curriculum
from fly_g1_policy.rl.networks import WalkerActor
from fly_g1_policy.rl.ppo import gae
from fly_g1_policy.rl.rewards import Reward, RewardTermCfg, reward_terms
from fly_g1_policy.schemas import RewardTerm, RLConfig
from fly_g1_sim.config import load_config, merge_config
from fly_g1_sim.terrain import make_terrain
from fly_g1_sim.typed_config import build, load, replace


def rl_config(name: str = "rl_smoke", **changes: object) -> RLConfig:
    """``config/<name>.yaml`` with ``changes`` merged over it, as an RLConfig."""
    return build(RLConfig, merge_config(load_config(name), changes), f"config/{name}.yaml")


def test_warm_started_actor_reproduces_the_walker() -> None:
    path = reference_model_file()
    actor = WalkerActor.from_walker(path, 187)
    session = onnx_session(path, 1)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 100)).astype(np.float32)
    ref = np.concatenate([session.run(["action"], {"actor_obs": x[i : i + 1]})[0] for i in range(3)])
    scan = rng.normal(size=(3, 187)).astype(np.float32)  # zero columns: the scan cannot change the output
    out = actor(torch.from_numpy(np.concatenate([x, scan], axis=1))).detach().numpy()
    assert np.abs(out - ref).max() < 1e-4


def test_height_scan_reads_zero_on_flat_ground_at_the_offset() -> None:
    scan = HeightScan()
    assert scan.size == 187
    flat = make_terrain("flat")
    s = scan.sample(np.array([0.0, 0.0, scan.offset]), 0.3, flat.ground_height)
    assert np.allclose(s, 0.0)


def test_height_scan_turns_with_the_heading() -> None:
    scan = HeightScan()
    w = scan.world_points(np.array([1.0, 2.0, 0.8]), math.pi / 2)
    forward = int(np.argmax(scan.points[:, 0] - np.abs(scan.points[:, 1])))  # (0.8, 0) in the yaw frame
    assert np.allclose(w[forward], [1.0, 2.0 + scan.points[forward, 0]])


def test_height_scan_sees_the_first_stair_ahead() -> None:
    scan = HeightScan()
    stairs = make_terrain("upstairs")
    cfg = load("terrains")
    x_front = cfg.feature_start - 0.1  # pelvis 0.1 m before the first tread: points ahead are higher
    s = scan.sample(np.array([x_front, 0.0, scan.offset]), 0.0, stairs.ground_height)
    ahead = scan.points[:, 0] > 0.15
    assert np.all(s[~ahead & (scan.points[:, 0] < 0.0)] == 0.0)
    assert np.all(s[ahead] < 0.0)


def test_terrain_difficulty_scales_the_stair_rise() -> None:
    full, half = make_terrain("upstairs"), make_terrain("upstairs", difficulty=0.5)
    x = np.array([5.0])
    assert half.ground_height(x, 0.0 * x)[0] == pytest.approx(0.5 * full.ground_height(x, 0.0 * x)[0])
    with pytest.raises(ValueError):
        make_terrain("upstairs", difficulty=-1.0)


def test_curriculum_promotes_demotes_and_ignores_stale_levels() -> None:
    cur = Curriculum(rl_config().curriculum)
    cur.report("upstairs", 0, True)
    cur.report("upstairs", 0, True)
    assert cur.level["upstairs"] == 1
    cur.report("upstairs", 0, False)  # from the old level: ignored
    assert cur.recent["upstairs"] == []
    cur.report("upstairs", 1, False)
    cur.report("upstairs", 1, False)
    assert cur.level["upstairs"] == 0
    w = cur.weights()
    assert (
        w.sum() == pytest.approx(1.0) and w[cur.terrains.index("upstairs")] >= w[cur.terrains.index("flat")]
    )


def test_gae_matches_a_hand_computed_case() -> None:
    r = np.array([[1.0], [2.0]], np.float32)
    v = np.array([[0.5], [0.25]], np.float32)
    d = np.array([[0.0], [1.0]], np.float32)
    adv, ret = gae(r, v, d, np.array([9.0], np.float32), gamma=0.9, lam=0.5)
    a1 = 2.0 - 0.25  # terminal: no bootstrap from last_values
    a0 = (1.0 + 0.9 * 0.25 - 0.5) + 0.9 * 0.5 * a1
    assert adv[:, 0] == pytest.approx([a0, a1])
    assert ret[:, 0] == pytest.approx([a0 + 0.5, a1 + 0.25])


def test_unknown_reward_term_or_param_is_an_error() -> None:
    sigma = RewardTerm(1.0, {"sigma": 0.25})
    with pytest.raises(ValueError, match="unknown terms"):
        reward_terms({"tracking_lin_vel": sigma, "jump_higher": RewardTerm(2.0)})
    with pytest.raises(ValueError, match=r"rewards.heading: params must be \['sigma'\]"):
        reward_terms({"heading": RewardTerm(0.5)})
    with pytest.raises(ValueError, match="params must be"):
        reward_terms({"orientation": RewardTerm(-2.0, {"sigma": 0.25})})
    terms = reward_terms({"tracking_lin_vel": sigma})
    assert terms["tracking_lin_vel"].params == {"sigma": 0.25} and terms["tracking_lin_vel"].weight == 1.0


def test_env_steps_with_the_training_timestep() -> None:
    from fly_g1_policy.rl.env import CRITIC_EXTRAS, TerrainEnv

    cfg = rl_config()
    env = TerrainEnv(cfg, np.random.default_rng(0))
    cur = Curriculum(cfg.curriculum)
    env.reset(cur.terrains, cur.weights(), cur.level, cur.levels)
    assert env.sim.model.opt.timestep == pytest.approx(0.005) and env.params.substeps == 4
    x, c = env.observe()
    assert x.shape == (287,) and c.shape == (287 + len(CRITIC_EXTRAS),)
    t0 = env.sim.time
    r, _term, _trunc, out = env.step(np.zeros(29))
    assert env.sim.time - t0 == pytest.approx(0.02) and np.isfinite(r) and out is None


def test_heading_drift_is_the_squared_yaw_change() -> None:
    from fly_g1_policy.rl.rewards import StepQuantities, heading_drift

    z = np.zeros(3)
    q = StepQuantities(z, z, np.array([0.0, 0.0, -1.0]), z, np.zeros(29), np.zeros(15), np.zeros(15),
                       False, yaw_drift=-0.3)  # fmt: skip
    assert heading_drift(q) == pytest.approx(0.09)
    assert Reward({"heading_drift": RewardTermCfg(heading_drift, -2.0)})(q)[0] == pytest.approx(-0.18)


def test_heading_is_a_bounded_kernel_of_the_yaw_drift() -> None:
    from fly_g1_policy.rl.rewards import StepQuantities, heading

    z = np.zeros(3)

    def q(drift: float) -> StepQuantities:
        return StepQuantities(z, z, np.array([0.0, 0.0, -1.0]), z, np.zeros(29), np.zeros(15),
                              np.zeros(15), False, yaw_drift=drift)  # fmt: skip

    assert heading(q(0.0), 0.35) == 1.0 and heading(q(0.35), 0.35) == pytest.approx(math.exp(-1.0))
    assert heading(q(-0.35), 0.35) == heading(q(0.35), 0.35) and 0.0 <= heading(q(math.pi), 0.35) < 1e-30


def test_start_frame_tracking_charges_turning_in_proportion_to_the_speed() -> None:
    from fly_g1_policy.rl.rewards import StepQuantities, tracking_lin_vel, tracking_lin_vel_start

    z = np.zeros(3)

    def q(speed: float, turned: float) -> StepQuantities:
        v_start = speed * np.array([math.cos(turned), math.sin(turned), 0.0])
        return StepQuantities(np.array([speed, 0.0, 0.0]), z, np.array([0.0, 0.0, -1.0]),
                              np.array([speed, 0.0, 0.0]), np.zeros(29), np.zeros(15), np.zeros(15), False,
                              v_start=v_start)  # fmt: skip

    assert tracking_lin_vel(q(0.8, 0.5), 0.35) == 1.0  # the heading frame turns with the robot: no cost
    assert tracking_lin_vel_start(q(0.8, 0.0), 0.35) == 1.0
    slow, fast = 1 - tracking_lin_vel_start(q(0.3, 0.5), 0.35), 1 - tracking_lin_vel_start(q(0.8, 0.5), 0.35)
    assert 0.0 < slow < fast
    err = 0.8**2 * (math.sin(0.5) ** 2 + (1 - math.cos(0.5)) ** 2)
    assert tracking_lin_vel_start(q(0.8, 0.5), 0.35) == pytest.approx(math.exp(-err / 0.35**2))


def test_the_critic_sees_the_heading_frame_velocity() -> None:
    from fly_g1_policy.rl.env import CRITIC_EXTRAS, TerrainEnv
    from fly_g1_sim.episode import roll_pitch_yaw

    cfg = rl_config()
    env = TerrainEnv(cfg, np.random.default_rng(0))
    cur = Curriculum(cfg.curriculum)
    env.reset(cur.terrains, cur.weights(), cur.level, cur.levels)
    env.step(np.zeros(29))
    yaw = roll_pitch_yaw(env.sim.base_quat())[2]
    v = env.sim.base_lin_vel()
    c, s = math.cos(yaw), math.sin(yaw)
    want = [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
    got = env.observe()[1][287 + CRITIC_EXTRAS.index("v_heading_x") :][:3]
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_the_heading_term_needs_its_sigma() -> None:
    from fly_g1_policy.rl.env import TerrainEnv

    cfg = rl_config()
    cfg = replace(cfg, rewards={**cfg.rewards, "heading": RewardTerm(0.5)})
    with pytest.raises(ValueError, match=r"rewards.heading: params must be \['sigma'\]"):
        TerrainEnv(cfg, np.random.default_rng(0))


def test_env_yaw_drift_is_wrapped_and_seen_by_the_critic() -> None:
    from fly_g1_policy.rl.env import CRITIC_EXTRAS, TerrainEnv
    from fly_g1_sim.episode import roll_pitch_yaw

    cfg = rl_config()
    env = TerrainEnv(cfg, np.random.default_rng(0))
    cur = Curriculum(cfg.curriculum)
    env.reset(cur.terrains, cur.weights(), cur.level, cur.levels)
    yaw = roll_pitch_yaw(env.sim.base_quat())[2]
    assert env.observe()[1][287 + CRITIC_EXTRAS.index("yaw_drift")] == pytest.approx(0.0, abs=1e-6)
    env.yaw0 = yaw - 0.1 + 2 * math.pi  # the same heading one turn away: drift 0.1, not 0.1 - 2 pi
    assert env.observe()[1][287 + CRITIC_EXTRAS.index("yaw_drift")] == pytest.approx(0.1, abs=1e-6)


def test_env_physics_puts_the_first_contract_envs_at_the_contract_timestep() -> None:
    from fly_g1_policy.rl.env import env_physics
    from fly_g1_sim.robot import robot_params

    cfg = rl_config(envs_per_worker=3, physics={"contract_envs": 1})
    physics, cache = env_physics(cfg)
    base = robot_params()
    want = [(base.timestep, base.substeps), (0.005, 4), (0.005, 4)]
    assert [(p.timestep, p.substeps) for p in physics] == want
    assert cache.max_models == cfg.physics.max_cached_models
    assert {p.timestep for p in env_physics(rl_config(physics={"contract_envs": 0}))[0]} == {0.005}
    with pytest.raises(ValueError, match="contract_envs"):
        env_physics(rl_config(envs_per_worker=3, physics={"contract_envs": 4}))


def test_a_contract_physics_episode_says_so_in_its_outcome() -> None:
    from fly_g1_policy.rl.env import TerrainEnv, env_physics

    cfg = rl_config()
    physics, cache = env_physics(cfg)
    outcomes = []
    for p in physics:
        env = TerrainEnv(cfg, np.random.default_rng(0), cache, p)
        cur = Curriculum(cfg.curriculum)
        env.reset(cur.terrains, cur.weights(), cur.level, cur.levels)
        out = None
        while out is None:
            out = env.step(np.zeros(29))[3]
        outcomes.append(out)
    assert [o.contract_physics for o in outcomes] == [True, False]
    assert all(np.isfinite(o.yaw_drift) for o in outcomes)


@pytest.mark.slow
def test_smoke_run_resumes_and_exports_a_controller(tmp_path: Path) -> None:
    from fly_g1_policy.r1 import R1Walker
    from fly_g1_policy.rl.run import RLTrainer
    from fly_g1_sim.runner import run_episode

    first = RLTrainer("rl_smoke", tmp_path, iterations=2)
    first.train(progress=False)
    resumed = RLTrainer("rl_smoke", tmp_path)
    assert resumed.resumed and resumed.iteration == 2
    assert torch.equal(first.actor.head.weight, resumed.actor.head.weight)
    resumed.train(progress=False)
    assert resumed.iteration == 3 and resumed.counters["samples"] == 3 * 2 * 16
    assert (tmp_path / "log.csv").is_file() and (tmp_path / "curves.png").is_file()
    onnx = resumed.export(tmp_path / "r1.onnx")
    walker = R1Walker(onnx)
    x = np.random.default_rng(1).normal(size=(1, 287)).astype(np.float32)
    got = walker.session.run(["action"], {"obs": x})[0]
    want = resumed.actor(torch.from_numpy(x)).detach().numpy()
    assert np.abs(got - want).max() < 1e-4
    rec = run_episode(walker, "flat", 0.5, max_calls=5)
    assert rec.steps == 5


@pytest.mark.slow
def test_a_run_continues_from_its_exported_checkpoint(tmp_path: Path) -> None:
    from fly_g1_policy.rl.run import RLError, RLTrainer

    first = RLTrainer("rl_smoke", tmp_path / "a", iterations=2)
    first.train(progress=False)
    onnx = first.export(tmp_path / "r1.onnx")
    cont = RLTrainer("rl_smoke", tmp_path / "b", init_from=onnx)
    assert cont.iteration == 2 and cont.counters == first.counters
    assert cont.curriculum.state() == first.curriculum.state() and len(cont.log) == 2
    for key, value in first.actor.state_dict().items():
        assert torch.allclose(value, cont.actor.state_dict()[key]), key
    assert torch.allclose(cont.ppo.log_std, first.ppo.log_std)
    for key, value in first.critic.state_dict().items():  # the exported critic comes along
        assert torch.equal(value, cont.critic.state_dict()[key]), key
    assert cont.warmup_until == 2  # a carried critic fits the actor: it moves at once
    with pytest.raises(RLError, match="another config in what its state means"):
        RLTrainer("rl", tmp_path / "c", init_from=onnx)
    import yaml

    tuned = load_config("rl_smoke")
    tuned["ppo"]["lr_bounds"] = [1.0e-6, 1.0e-3]  # retuning PPO between runs is allowed and recorded
    (tmp_path / "tuned.yaml").write_text(yaml.safe_dump(tuned))
    retuned = RLTrainer(str(tmp_path / "tuned.yaml"), tmp_path / "d", init_from=onnx)
    assert retuned.iteration == 2
    assert retuned.lineage == [
        {"checkpoint": str(onnx), "iteration": 2, "actor_iteration": 2, "config_digest": first.digest,
         "changed": ["ppo.lr_bounds"], "critic_iteration": 2}
    ]  # fmt: skip
    assert retuned.provenance()["lineage"] == retuned.lineage
    import json

    best = first.export(tmp_path / "best.onnx", "best")
    prov = json.loads(best.with_name("best.provenance.json").read_text())
    assert prov["exported"]["which"] == "best" and prov["exported"]["iteration"] <= first.iteration
    from_best = RLTrainer("rl_smoke", tmp_path / "e", init_from=best)
    assert from_best.lineage[-1]["actor_iteration"] == prov["exported"]["iteration"]
    from fly_g1_policy.rl.run import critic_file

    critic_file(onnx).unlink()  # without the file a continuation fits a new critic
    anew = RLTrainer("rl_smoke", tmp_path / "f", init_from=onnx)
    assert "critic_iteration" not in anew.lineage[-1]
    assert not torch.equal(first.critic.net[0].weight, anew.critic.net[0].weight)
    assert anew.warmup_until == 2 + rl_config().ppo.value_warmup  # a new critic is fitted first


def _ppo(separate: bool, lr: float = 1e-3):
    """A small PPO (4 scan inputs) and a fixed random batch whose returns are all 100."""
    from fly_g1_policy.rl.networks import Critic
    from fly_g1_policy.rl.ppo import ACTING, PPO, Batch

    torch.manual_seed(0)
    actor = WalkerActor(4)
    critic = Critic(104 + 4, torch.zeros(100), torch.ones(100))
    ppo_cfg = rl_config("rl").ppo
    cfg = replace(ppo_cfg, lr_bounds=[lr, lr], learning_rate=lr, epochs=1)
    cfg = replace(cfg, critic_learning_rate=1e-3 if separate else None)
    ppo = PPO(actor, critic, cfg)
    g = torch.Generator().manual_seed(1)
    n = 64
    a_obs = torch.randn(n, 104, generator=g)
    c_obs = torch.cat([a_obs, torch.randn(n, 4, generator=g)], dim=1)
    acts = torch.randn(n, len(ACTING), generator=g) * 0.1
    mu, logp, _ = ppo.evaluate(a_obs, c_obs, acts)
    return ppo, Batch(a_obs, c_obs, acts, logp, mu, torch.randn(n, generator=g), 100.0 * torch.ones(n))


def _actor_step(value_scale: float) -> torch.Tensor:
    """The change of the actor's weights in one update (separate critic) with returns x ``value_scale``."""
    ppo, batch = _ppo(separate=True)
    batch.returns *= value_scale
    before = torch.cat([p.detach().flatten().clone() for p in ppo.actor.parameters()])
    ppo.update(batch, critic_only=False, rng=np.random.default_rng(0))
    return torch.cat([p.detach().flatten() for p in ppo.actor.parameters()]) - before


def test_a_separate_critic_optimiser_keeps_the_actor_step_independent_of_the_value_loss() -> None:
    """critic_learning_rate: the critic's gradient is clipped on its own, so returns 100 times larger
    leave the actor's step exactly as it was."""
    assert torch.allclose(_actor_step(0.01), _actor_step(1.0), atol=1e-7)


def test_the_critic_fits_at_its_own_rate_while_the_actor_rate_is_low() -> None:
    """With the actor's rate at 1e-5 (rl.yaml's ceiling) the one-optimiser critic barely moves towards
    returns of 100 in 40 critic-only updates; its own 1e-3 optimiser gets most of the way."""

    def value_loss(separate: bool) -> tuple[float, float]:
        ppo, batch = _ppo(separate, lr=1e-5)
        rng = np.random.default_rng(0)
        first = ppo.update(batch, critic_only=True, rng=rng)["value_loss"]
        for _ in range(40):
            last = ppo.update(batch, critic_only=True, rng=rng)["value_loss"]
        return first, last

    first, last = value_loss(separate=True)
    joint_first, joint_last = value_loss(separate=False)
    assert last < 0.1 * first, (first, last)
    assert joint_last > 0.5 * joint_first, (joint_first, joint_last)


def test_contract_physics_replaces_only_the_timestep(tmp_path: Path) -> None:
    """--physics contract: rollouts at the evaluation's 1 ms x 20; the rest of the config stays."""
    from fly_g1_policy.rl.run import RLError, RLTrainer
    from fly_g1_sim.robot import robot_params

    base = robot_params()
    train = RLTrainer("rl_smoke", tmp_path / "a")
    contract = RLTrainer("rl_smoke", tmp_path / "b", physics="contract")
    assert (contract.cfg.physics.timestep, contract.cfg.physics.substeps) == (base.timestep, base.substeps)
    physics = {"contract": contract.cfg_dict["physics"], "train": train.cfg_dict["physics"]}
    rest = {k: {n: v for n, v in p.items() if n not in ("timestep", "substeps")} for k, p in physics.items()}
    assert rest["contract"] == rest["train"]
    assert contract.digest != train.digest  # a state of one cannot be resumed as the other
    with pytest.raises(RLError, match="train or contract"):
        RLTrainer("rl_smoke", tmp_path / "c", physics="coarse")


def test_the_one_optimiser_layout_keeps_the_parameter_order_of_older_states() -> None:
    """Without critic_learning_rate the Adam state of runs 1-7 (state.pt) must map onto the same
    parameters: actor, critic, log std, in that order."""
    ppo, _ = _ppo(separate=False)
    expected = [*ppo.actor.parameters(), *ppo.critic.parameters(), ppo.log_std]
    got = ppo.optimizer.param_groups[0]["params"]
    assert len(got) == len(expected) and all(a is b for a, b in zip(got, expected, strict=True))


@pytest.mark.slow
def test_snapshots_are_state_copies_at_their_period_and_outside_the_digest(tmp_path: Path) -> None:
    from fly_g1_policy.rl.run import RLError, RLTrainer

    cfg = tmp_path / "snap.yaml"
    cfg.write_text("base: rl_smoke\nsave_every: 1\nsnapshot_every: 2\n")
    run = RLTrainer(str(cfg), tmp_path / "run", iterations=3)
    run.train(progress=False)
    snaps = sorted(p.name for p in (tmp_path / "run" / "snapshots").iterdir())
    assert snaps == ["state-00002.pt"]
    assert torch.load(tmp_path / "run" / "snapshots" / snaps[0], weights_only=False)["iteration"] == 2
    cfg.write_text("base: rl_smoke\nsave_every: 1\nsnapshot_every: 0\n")
    assert RLTrainer(str(cfg), tmp_path / "run").resumed
    cfg.write_text("base: rl_smoke\nsave_every: 2\nsnapshot_every: 3\n")
    with pytest.raises(RLError, match="multiple of save_every"):
        RLTrainer(str(cfg), tmp_path / "other")
