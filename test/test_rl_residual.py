"""The residual policy on a frozen R1: it starts as its base exactly (torch and ONNX), PPO moves only the
residual, the height-scan gate, fixed curriculum levels, the plain config unchanged, and a residual run
that starts from a plain checkpoint, resumes and exports an R1 controller."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from fly_g1_policy.height_scan import HeightScan
from fly_g1_policy.rl.curriculum import Curriculum, EnvLevels
from fly_g1_policy.rl.networks import Critic, WalkerActor, export_onnx
from fly_g1_policy.rl.ppo import ACTING, PPO, Batch
from fly_g1_policy.rl.residual import ResidualActor, build_actor
from fly_g1_policy.schemas import DistanceLevels, RLResidual
from fly_g1_sim.config import ConfigError
from fly_g1_sim.typed_config import build, load, replace

RESIDUAL = {
    "hidden": [16, 8],
    "activation": "silu",
    "scale": 0.5,
    "gate": {"step_low": 0.07, "step_high": 0.09},
}


def _spec(section: dict) -> RLResidual:
    """A config's ``residual`` section, built and checked as the typed loader does."""
    return build(RLResidual, section, "test", "residual")


def _base(n_scan: int = 187, seed: int = 0) -> WalkerActor:
    """A base with random weights everywhere (scan columns included) and a non-trivial normaliser."""
    torch.manual_seed(seed)
    base = WalkerActor(n_scan)
    with torch.no_grad():
        base.obs_mean.uniform_(-1.0, 1.0)
        base.obs_std.uniform_(0.5, 2.0)
        base.action_scale.uniform_(0.5, 1.5)
    return base


def _inputs(n: int, n_scan: int = 187, seed: int = 1) -> torch.Tensor:
    return torch.from_numpy(np.random.default_rng(seed).normal(size=(n, 100 + n_scan)).astype(np.float32))


def _randomise(actor: ResidualActor) -> None:
    """Non-zero residual weights (a trained residual)."""
    with torch.no_grad():
        for p in actor.mlp.parameters():
            p.normal_(0.0, 0.5)


def test_a_zero_initialised_residual_reproduces_its_base_exactly_in_torch() -> None:
    x = _inputs(64)
    for gate in (None, (0.07, 0.09)):
        actor = ResidualActor(_base(), (16, 8), 0.5, gate=gate, scan=HeightScan())
        assert torch.equal(actor(x), actor.base(x))


def test_the_exported_residual_reproduces_the_plain_export_exactly(tmp_path: Path) -> None:
    from fly_g1_policy.reference import onnx_session

    base = _base()
    export_onnx(base, tmp_path / "plain.onnx", {}, ("obs", "action"))
    export_onnx(build_actor(_spec(RESIDUAL), HeightScan(), base), tmp_path / "res.onnx", {},
                ("obs", "action"))  # fmt: skip
    plain, res = onnx_session(tmp_path / "plain.onnx", 1), onnx_session(tmp_path / "res.onnx", 1)
    assert [(i.name, i.shape) for i in res.get_inputs()] == [(i.name, i.shape) for i in plain.get_inputs()]
    assert [(o.name, o.shape) for o in res.get_outputs()] == [(o.name, o.shape) for o in plain.get_outputs()]
    x = _inputs(8).numpy()
    for row in x:
        a = res.run(None, {"obs": row[None]})[0]
        b = plain.run(None, {"obs": row[None]})[0]
        assert np.array_equal(a, b)


def test_the_residual_acts_on_the_acting_outputs_only_within_its_scale() -> None:
    actor = ResidualActor(_base(), (16, 8), 0.5)
    _randomise(actor)
    x = _inputs(64)
    diff = (actor(x) - actor.base(x)).detach()
    arms = torch.ones(29, dtype=torch.bool)
    arms[ACTING] = False
    assert torch.all(diff[:, arms] == 0.0)
    assert diff[:, ACTING].abs().max() > 0.0 and diff.abs().max() <= 0.5 + 1e-6


def _scan_inputs(rise_m: float, scan: HeightScan) -> torch.Tensor:
    """(1, 287) inputs whose scan sees ground ``rise_m`` higher from x = 0.25 m on (a riser ahead)."""
    ground = np.where(scan.points[:, 0] > 0.25, rise_m, 0.0)
    s = scan.scaled(np.array([[scan.offset]]), ground[None])
    return torch.cat([_inputs(1)[:, :100], torch.from_numpy(s)], dim=1)


def test_the_gate_keeps_the_base_action_exactly_where_no_riser_is_seen() -> None:
    scan = HeightScan()
    actor = ResidualActor(_base(), (16, 8), 0.5, gate=(0.07, 0.09), scan=scan)
    _randomise(actor)
    for rise, gate in ((0.0, 0.0), (0.06, 0.0), (0.08, 0.5), (0.10, 1.0), (-0.10, 1.0)):
        x = _scan_inputs(rise, scan)
        assert float(actor.gate(x)[0]) == pytest.approx(gate, abs=1e-5), rise
        same = torch.equal(actor(x), actor.base(x))
        assert same == (gate == 0.0), rise


def test_a_rises_only_gate_opens_on_a_riser_ahead_and_stays_shut_on_a_drop() -> None:
    scan = HeightScan()
    actor = ResidualActor(_base(), (16, 8), 0.5, gate=(0.07, 0.09), scan=scan, rises_only=True)
    _randomise(actor)
    for rise, gate in ((0.10, 1.0), (0.08, 0.5), (-0.10, 0.0), (-0.20, 0.0)):
        x = _scan_inputs(rise, scan)
        assert float(actor.gate(x)[0]) == pytest.approx(gate, abs=1e-5), rise
        assert torch.equal(actor(x), actor.base(x)) == (gate == 0.0), rise


def _ppo(separate: bool) -> tuple[PPO, Batch]:
    """A PPO on a residual actor (4 scan inputs, no gate) and a fixed random batch."""
    actor = ResidualActor(_base(4), (16, 8), 0.5)
    critic = Critic(104 + 4, torch.zeros(100), torch.ones(100))
    cfg = replace(load("rl").ppo, lr_bounds=[1e-3, 1e-3], learning_rate=1e-3, epochs=1,
                  critic_learning_rate=1e-3 if separate else None)  # fmt: skip
    ppo = PPO(actor, critic, cfg)
    g = torch.Generator().manual_seed(1)
    n = 64
    a_obs = torch.randn(n, 104, generator=g)
    c_obs = torch.cat([a_obs, torch.randn(n, 4, generator=g)], dim=1)
    acts = actor(a_obs).detach()[:, ACTING] + 0.1 * torch.randn(n, len(ACTING), generator=g)
    mu, logp, _ = ppo.evaluate(a_obs, c_obs, acts)
    return ppo, Batch(a_obs, c_obs, acts, logp, mu, torch.randn(n, generator=g), torch.zeros(n))


def test_one_ppo_update_leaves_the_base_bit_identical_and_moves_the_residual() -> None:
    ppo, batch = _ppo(separate=True)
    base = {k: v.clone() for k, v in ppo.actor.base.state_dict().items()}
    residual = {k: v.clone() for k, v in ppo.actor.mlp.state_dict().items()}
    ppo.update(batch, critic_only=False, rng=np.random.default_rng(0))
    assert all(torch.equal(v, ppo.actor.base.state_dict()[k]) for k, v in base.items())
    assert any(not torch.equal(v, ppo.actor.mlp.state_dict()[k]) for k, v in residual.items())


@pytest.mark.parametrize("separate", [True, False])
def test_the_optimisers_hold_no_base_parameter(separate: bool) -> None:
    ppo, _ = _ppo(separate)
    held = {id(p) for o in ppo.optimizers for g in o.param_groups for p in g["params"]}
    assert not held & {id(p) for p in ppo.actor.base.parameters()}
    actor_group = {id(p) for g in ppo.optimizer.param_groups for p in g["params"]}
    assert {id(p) for p in ppo.actor.mlp.parameters()} | {id(ppo.log_std)} <= actor_group


def test_a_plain_config_builds_the_plain_actor(tmp_path: Path) -> None:
    from fly_g1_policy.rl.run import RLTrainer

    assert type(build_actor(load("rl_smoke").residual, HeightScan())) is WalkerActor
    trainer = RLTrainer("rl_smoke", tmp_path)
    assert type(trainer.actor) is WalkerActor and trainer.residual_base is None
    assert "residual" not in trainer.provenance()
    names = {id(p) for p in trainer.actor.parameters()}
    assert names <= {id(p) for p in trainer.ppo.optimizer.param_groups[0]["params"]}


def test_a_residual_section_with_an_unknown_key_is_an_error() -> None:
    with pytest.raises(ConfigError, match=r"unknown key 'residual\.width'"):
        _spec({**RESIDUAL, "width": 3})
    with pytest.raises(ConfigError, match="step_low"):
        build_actor(_spec({**RESIDUAL, "gate": {"step_low": 0.1, "step_high": 0.05}}), HeightScan())


def test_fixed_levels_hold_their_terrains_through_reports_and_loads() -> None:
    cfg = replace(load("rl_smoke").curriculum, fixed_levels={"upstairs": 1})
    cur = Curriculum(cfg)
    assert cur.level == {"flat": 0, "upstairs": 1}
    for _ in range(4):
        cur.report("upstairs", 1, False)  # would demote an unheld type
        cur.report("flat", 0, True)
    assert cur.level == {"flat": 1, "upstairs": 1} and cur.recent["upstairs"] == [False, False]
    cur.load({"level": {"flat": 0, "upstairs": 0}, "recent": {"flat": [], "upstairs": [True]},
              "episodes": {"flat": 0, "upstairs": 9}})  # fmt: skip
    assert cur.level["upstairs"] == 1 and cur.recent["upstairs"] == []
    dist = replace(cfg, distance=DistanceLevels(promote_distance=2.4, demote_fraction=0.5))
    lv = EnvLevels(dist, (1, 3), {"flat": 1, "upstairs": 0}, 0.7, 12.0, seed=0)
    assert set(lv.table[:, :, 1].ravel()) == {1}
    assert lv.report(0, 0, "upstairs", 1, progress_m=0.0, speed=0.8) == 0
    with pytest.raises(ValueError, match="fixed_levels"):
        Curriculum(replace(cfg, fixed_levels={"upstairs": 2}))


def _residual_config(tmp_path: Path, residual: dict | None = None) -> str:
    """rl_smoke with a residual section (default :data:`RESIDUAL`) and upstairs held at 1.0."""
    path = tmp_path / "rl_smoke_residual.yaml"
    path.write_text(yaml.safe_dump({"base": "rl_smoke", "residual": residual or RESIDUAL,
                                    "curriculum": {"fixed_levels": {"upstairs": 1}}}))  # fmt: skip
    return str(path)


def test_a_residual_run_puts_a_plain_checkpoint_in_its_frozen_base(tmp_path: Path) -> None:
    from fly_g1_policy.rl.run import RLError, RLTrainer

    plain = RLTrainer("rl_smoke", tmp_path / "plain")
    with torch.no_grad():
        for p in plain.actor.parameters():
            p.add_(0.01 * torch.randn_like(p))
    onnx = plain.export(tmp_path / "plain.onnx")
    res = RLTrainer(_residual_config(tmp_path), tmp_path / "res", init_from=onnx)
    assert isinstance(res.actor, ResidualActor)
    for key, value in plain.actor.state_dict().items():
        assert torch.equal(value, res.actor.base.state_dict()[key]), key
    assert all(not p.requires_grad for p in res.actor.base.parameters())
    x = _inputs(16)
    assert torch.equal(res.actor(x), plain.actor(x))
    assert not torch.equal(plain.critic.net[0].weight, res.critic.net[0].weight)  # a new critic
    assert res.ppo.lr == load("rl_smoke").ppo.learning_rate
    assert res.lineage[-1]["residual_base"] is True and res.lineage[-1]["checkpoint"] == str(onnx)
    assert "residual" in res.lineage[-1]["changed"]
    prov = res.provenance()
    assert prov["residual"]["base"]["checkpoint"] == str(onnx) and "residual" in prov["kind"]
    assert res.curriculum.level["upstairs"] == 1
    with pytest.raises(RLError, match="residual checkpoint"):
        RLTrainer("rl_smoke", tmp_path / "back", init_from=res.export(tmp_path / "res.onnx"))


@pytest.mark.slow
def test_a_residual_smoke_run_resumes_and_exports_an_r1_controller(tmp_path: Path) -> None:
    from fly_g1_policy.model_check import R1_TOLERANCE, r1_errors
    from fly_g1_policy.r1 import R1Walker
    from fly_g1_policy.rl.evaluate import checkpoint_error
    from fly_g1_policy.rl.run import RLTrainer
    from fly_g1_sim.runner import run_episode

    ungated = {k: v for k, v in RESIDUAL.items() if k != "gate"}  # 0.4 s episodes see no riser
    config = _residual_config(tmp_path, ungated)
    first = RLTrainer(config, tmp_path / "run", iterations=2)
    base = {k: v.clone() for k, v in first.actor.base.state_dict().items()}
    first.train(progress=False)
    assert all(torch.equal(v, first.actor.base.state_dict()[k]) for k, v in base.items())
    assert first.actor.mlp[-1].weight.abs().max() > 0.0  # one actor update after the critic warm-up
    resumed = RLTrainer(config, tmp_path / "run")
    assert resumed.resumed and resumed.iteration == 2
    for key, value in first.actor.state_dict().items():
        assert torch.equal(value, resumed.actor.state_dict()[key]), key
    resumed.train(progress=False)
    assert resumed.iteration == 3
    onnx = resumed.export(tmp_path / "r1_residual.onnx")
    assert checkpoint_error(str(onnx)) is None
    walker = R1Walker(onnx)
    prov = json.loads(walker.metadata["provenance"])
    assert walker.metadata["fly_g1_kind"] == "r1" and json.loads(walker.metadata["inputs"]) == {
        "walker": 100, "height_scan": 187,
    }  # fmt: skip
    assert prov["residual"]["config"] == ungated
    x = np.random.default_rng(1).normal(size=(1, 287)).astype(np.float32)
    got = walker.session.run(["action"], {"obs": x})[0]
    want = resumed.actor(torch.from_numpy(x)).detach().numpy()
    assert np.abs(got - want).max() < 1e-5
    assert r1_errors(onnx)["max_err_a"] <= R1_TOLERANCE
    assert run_episode(walker, "flat", 0.5, max_calls=5).steps == 5
    cont = RLTrainer(config, tmp_path / "cont", init_from=onnx)  # a residual run moves between machines
    for key, value in resumed.actor.state_dict().items():
        assert torch.equal(value, cont.actor.state_dict()[key]), key
    assert cont.iteration == 3 and cont.ppo.lr == resumed.ppo.lr
    assert "residual_base" not in cont.lineage[-1]


def test_the_shipped_residual_config_holds_the_stairs_at_the_evaluation_rise() -> None:
    cfg = load("rl_stairs_residual")
    cur = cfg.curriculum
    assert {cur.levels[k] for k in cur.fixed_levels.values()} == {1.0}
    assert cur.weights["upstairs"] + cur.weights["downstairs"] >= 0.5 * sum(cur.weights.values())
    actor = build_actor(cfg.residual, HeightScan())
    assert isinstance(actor, ResidualActor) and actor.gate_steps is not None
