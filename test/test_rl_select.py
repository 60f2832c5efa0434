"""R1 evaluation and checkpoint-selection conditions (fly_g1_policy.rl.evaluate, fly_g1_policy.rl.select)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fly_g1_policy.rl.evaluate import conditions
from fly_g1_policy.rl.select import rank, validation_conditions
from fly_g1_policy.schemas import ValidationConfig
from fly_g1_sim.config import ConfigError
from fly_g1_sim.episode import load_protocol
from fly_g1_sim.terrain import make_terrain
from fly_g1_sim.typed_config import build, load, replace

RANDOM = {"rough", "discrete_steps"}


def test_evaluation_conditions_are_the_63_plus_unseen_seeds_of_the_random_terrains() -> None:
    conds = conditions(unseen=2, first_unseen_seed=5000)
    study = [c for c in conds if c[1] is None]
    assert len(study) == 63
    unseen = [c for c in conds if c[1] is not None]
    assert {c[0] for c in unseen} == RANDOM and {c[1] for c in unseen} == {5000, 5001}
    assert len(unseen) == 2 * len(RANDOM) * 9


def test_validation_never_uses_an_evaluation_yaw_offset_or_seed() -> None:
    conds = validation_conditions(load("validation"))
    cfg = load("validation")
    assert len(conds) == 7 * 3 * len(cfg.yaw_offsets)
    assert not {c[3] for c in conds} & set(load_protocol().yaw_offsets)
    eval_seeds = {make_terrain(c[0]).seed for c in conds}
    assert all(c[1] not in eval_seeds for c in conds if c[1] is not None)
    assert {c[0] for c in conds if c[1] is not None} == RANDOM


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [("yaw_offsets", [0.0, 0.03], "evaluation's"), ("seeds", [1500], "training"), ("seeds", [5001], "unseen"),
     ("seeds", [7], "evaluation"), ("seeds", [], "non-empty")],
)  # fmt: skip
def test_validation_config_that_overlaps_evaluation_or_training_is_refused(key, value, match) -> None:
    cfg = replace(load("validation"), **{key: value})
    with pytest.raises(ConfigError, match=match):
        validation_conditions(cfg)


def test_validation_config_without_its_keys_is_refused() -> None:
    with pytest.raises(ConfigError, match="missing key 'seeds'"):
        build(ValidationConfig, {"yaw_offsets": [0.025]}, "config/validation.yaml")


def test_rank_orders_by_successes_then_progress() -> None:
    def row(ok: bool, dx: float) -> dict:
        return {"success": ok, "forward_displacement": dx, "required_displacement": 2.0}

    results = {"a": [row(True, 3.0), row(False, 0.5)], "b": [row(True, 2.5), row(False, 1.5)],
               "c": [row(False, 1.0), row(False, 1.0)]}  # fmt: skip
    ranked = rank(results)
    assert [r[0] for r in ranked] == ["b", "a", "c"]
    assert ranked[0][1] == 1 and ranked[0][2] == pytest.approx((1.0 + 0.75) / 2)


@pytest.mark.slow
def test_select_runs_the_candidates_and_names_a_pick(tmp_path: Path, monkeypatch, capsys) -> None:
    import json

    from fly_g1_policy.rl import select

    monkeypatch.setattr(select, "validation_conditions", lambda cfg, name: [("flat", None, 0.5, 0.025)])
    out = tmp_path / "select.json"
    ckpt = str(Path(__file__).resolve().parent.parent / "models" / "r1.onnx")
    assert select.main([ckpt, "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    assert f"pick: {ckpt}" in capsys.readouterr().out
    rows = json.loads(out.read_text())["results"][ckpt]
    assert len(rows) == 1 and rows[0]["yaw_offset"] == 0.025


@pytest.mark.slow
def test_select_exports_the_pick_with_its_provenance(tmp_path: Path, monkeypatch) -> None:
    from fly_g1_policy.rl import select

    monkeypatch.setattr(select, "validation_conditions", lambda cfg, name: [("flat", None, 0.5, 0.025)])
    models = Path(__file__).resolve().parent.parent / "models"
    dest = tmp_path / "picked.onnx"
    argv = [str(models / "t_graph.onnx"), "--controller", "t_graph", "--workers", "1", "--no-progress"]
    assert select.main([*argv, "--out", str(tmp_path / "s.json"), "--export-pick", str(dest)]) == 0
    assert dest.read_bytes() == (models / "t_graph.onnx").read_bytes()
    assert (tmp_path / "picked.provenance.json").is_file()


def test_select_refuses_a_missing_checkpoint(tmp_path: Path, capsys) -> None:
    from fly_g1_policy.rl import select

    assert select.main([str(tmp_path / "none.onnx")]) == 2
    assert "checkpoint not found" in capsys.readouterr().err


@pytest.mark.parametrize(("controller", "model"), [("r1", "t_graph.onnx"), ("t_graph", "r1.onnx")])
def test_select_refuses_a_checkpoint_of_another_controller_kind(controller, model, tmp_path, capsys) -> None:
    from fly_g1_policy.rl import select

    ckpt = str(Path(__file__).resolve().parent.parent / "models" / model)
    out = tmp_path / "select.json"
    assert select.main([ckpt, "--controller", controller, "--out", str(out), "--no-progress"]) == 2
    assert "error" in capsys.readouterr().err and not out.exists()


@pytest.mark.slow
def test_evaluate_runs_a_student_checkpoint(tmp_path: Path, monkeypatch, capsys) -> None:
    import json

    from fly_g1_policy.rl import evaluate

    monkeypatch.setattr(evaluate, "conditions", lambda unseen, first: [("flat", None, 0.5, 0.0)])
    ckpt = str(Path(__file__).resolve().parent.parent / "models" / "t_graph.onnx")
    out = tmp_path / "eval.json"
    argv = ["--checkpoint", ckpt, "--controller", "t_graph", "--workers", "1", "--out", str(out)]
    argv.append("--no-progress")
    assert evaluate.main(argv) == 0
    blob = json.loads(out.read_text())
    assert blob["controller"] == "t_graph" and len(blob["rows"]) == 1
    assert blob["rows"][0]["terrain"] == "flat" and blob["rows"][0]["steps"] > 0


def test_the_stairs_suite_is_the_validation_suite_narrowed_to_the_stairs() -> None:
    from fly_g1_policy.rl.select import validation_conditions

    full = validation_conditions(load("validation"))
    stairs = validation_conditions(load("validation_stairs"), "validation_stairs")
    assert stairs == [c for c in full if c[0] in ("upstairs", "downstairs")] and len(stairs) == 24
