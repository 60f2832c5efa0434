"""The resource-matched controls' plan, stages and table (config/controls.yaml, fly_g1_study/controls*)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import fly_g1_policy.schemas  # noqa: F401 - registers the training schemas
from fly_g1_policy.schemas import TrainConfig
from fly_g1_policy.train.run import _digest
from fly_g1_sim.config import ConfigError
from fly_g1_sim.typed_config import load, replace, to_dict
from fly_g1_study.controls import run_unit
from fly_g1_study.controls_plan import plan_units, variant_text, write_variant
from fly_g1_study.controls_report import arm_row, controls_table, write_report
from fly_g1_study.schemas import ControlsConfig


def _variant(cfg: ControlsConfig, unit, tmp_path: Path) -> TrainConfig:
    path = tmp_path / f"{unit.unit_id}.yaml"
    path.write_text(variant_text(cfg, unit))
    return load(path, TrainConfig)


def test_units_cover_every_arm_and_seed() -> None:
    cfg = load("controls", ControlsConfig)
    ids = [u.unit_id for u in plan_units(cfg)]
    assert len(ids) == len(set(ids)) == len(cfg.arms) * len(cfg.seeds)


def test_arms_of_one_seed_differ_only_by_their_core(tmp_path: Path) -> None:
    cfg = load("controls", ControlsConfig)
    seed0 = [u for u in plan_units(cfg) if u.seed == 0]
    dicts = [to_dict(_variant(cfg, u, tmp_path)) for u in seed0 if "core_kind" not in u.arm.changes]
    core_keys = {"control"}
    strip = [{k: v for k, v in d.items() if k not in core_keys} for d in dicts]
    assert all(s == strip[0] for s in strip[1:])
    assert len({json.dumps(d["control"], sort_keys=True) for d in dicts}) == len(dicts)


def test_seed_moves_training_init_and_graph_seed_together(tmp_path: Path) -> None:
    cfg = load("controls", ControlsConfig)
    base = load(cfg.train_config, TrainConfig)
    units = {u.unit_id: u for u in plan_units(cfg)}
    one = _variant(cfg, units["random_ei_s1"], tmp_path)
    assert (one.seed, one.core_init_seed, one.control.seed) == (base.seed + 1, base.core_init_seed + 1, 1)


def test_training_budget_is_the_shared_config(tmp_path: Path) -> None:
    cfg = load("controls", ControlsConfig)
    base = to_dict(load(cfg.train_config, TrainConfig))
    for unit in plan_units(cfg):
        d = to_dict(_variant(cfg, unit, tmp_path))
        for key in ("iterations", "rollout", "learner", "mixing", "teacher_checkpoint", "snapshot_every"):
            assert d[key] == base[key], (unit.unit_id, key)


def test_variant_file_is_stable(tmp_path: Path) -> None:
    cfg = replace(load("controls", ControlsConfig), runs_dir=str(tmp_path))
    unit = plan_units(cfg)[0]
    first = write_variant(cfg, unit)
    digest = _digest(load(first, TrainConfig))
    assert write_variant(cfg, unit).read_text() == first.read_text()
    assert _digest(load(first, TrainConfig)) == digest


def test_unknown_arm_key_is_rejected(tmp_path: Path) -> None:
    bad = tmp_path / "controls_bad.yaml"
    bad.write_text("base: controls\narms:\n  - {name: a, label: A, changes: {}, colour: red}\n")
    with pytest.raises(ConfigError, match="colour"):
        load(bad, ControlsConfig)


def test_duplicate_arms_are_rejected(tmp_path: Path) -> None:
    bad = tmp_path / "controls_dup.yaml"
    bad.write_text(
        "base: controls\narms:\n  - {name: a, label: A, changes: {}}\n  - {name: a, label: B, changes: {}}\n"
    )
    with pytest.raises(ConfigError, match="unique"):
        load(bad, ControlsConfig)


def _summary(arm: str, seed: int, successes: int, conditions: int = 63) -> dict:
    ok = {f"flat|0.5|{i}": i < successes for i in range(conditions)}
    return {
        "arm": arm, "label": arm.upper(), "seed": seed, "unit": f"{arm}_s{seed}",
        "checkpoint": {"iteration": 30},
        "training": {"samples_collected": 100, "gradient_steps": 10, "cpu_s": 3600.0},
        "curve": [{"samples_collected": 50, "successes": 1, "episodes": 84, "mean_progress": 0.3}],
        "study": {"headline": {"ResetSuccess": 0}, "success": ok, "flat_ev": [[0.5, 0.2], [0.8, 0.3]],
                  "survival_s": [2.0, 12.0], "progress": [0.1, 1.0],
                  "reset_fall_s": [1.0, 1.2], "hv_delta": [2.0], "prop_delta": [4.0]},
        "unseen": {"successes": 1, "episodes": 54},
        "loss": [[10 * i, 1.0 / (i + 1)] for i in range(10)],
    }  # fmt: skip


def test_arm_row_pools_seeds() -> None:
    row = arm_row([_summary("a", 0, 10), _summary("a", 1, 20)], resamples=50)
    assert (row["success"], row["conditions"], row["unseen"], row["unseen_episodes"]) == (30, 126, 2, 108)
    assert row["success_low"] < 30 / 126 < row["success_high"]
    assert row["cpu_h"] == pytest.approx(2.0)
    assert row["final_loss"] == pytest.approx(sum(1.0 / (i + 1) for i in range(5, 10)) / 5)


def test_table_follows_arm_order_and_skips_missing() -> None:
    table = controls_table([_summary("b", 0, 1), _summary("a", 0, 2)], ["a", "c", "b"], resamples=20)
    assert [r["arm"] for r in table] == ["a", "b"]


def test_report_files(tmp_path: Path) -> None:
    models = tmp_path / "models"
    models.mkdir()
    for s in (_summary("a", 0, 5), _summary("b", 0, 7)):
        (models / f"{s['unit']}.summary.json").write_text(json.dumps(s))
    res = write_report(models, tmp_path / "report", ["a", "b"], resamples=20)
    assert "5/63" in res["md"].read_text() and "7/63" in res["md"].read_text()
    assert res["figure"].stat().st_size > 0 and res["csv"].read_text().count("\n") == 3
    assert "base64" in res["html"].read_text()
    assert "| a_s0 | 100 | 10 | 30 | 1/84 | 0.30 | 60.0 | - |" in res["md"].read_text()


def test_report_without_summaries_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="summary"):
        write_report(tmp_path, tmp_path / "report", ["a"])


@pytest.mark.slow
def test_smoke_unit_end_to_end(tmp_path: Path) -> None:
    cfg = load("controls_smoke", ControlsConfig)
    cfg = replace(cfg, runs_dir=str(tmp_path / "runs"), models_dir=str(tmp_path / "models"),
                  output=str(tmp_path / "results"))  # fmt: skip
    unit = plan_units(cfg)[0]
    run_unit(cfg, unit, progress=False)
    blob = json.loads((tmp_path / "models" / f"{unit.unit_id}.summary.json").read_text())
    assert [c["iteration"] for c in blob["curve"]] == [1, 2]
    assert blob["training"]["cpu_s"] > 0 and blob["training"]["iterations"] == 2
    assert blob["study"]["success"] and blob["study"]["reset_runs"] == 1
    assert (tmp_path / "models" / f"{unit.unit_id}.onnx").is_file()


def test_cpu_line_counts_only_measured_evaluations() -> None:
    from fly_g1_study.controls_report import cpu_line

    a, b = _summary("a", 0, 1), _summary("b", 0, 1)
    a["evaluation_cpu_s"] = {"validate": 1800.0, "evaluate": 1800.0}
    line = cpu_line([a, b])
    assert "training 2.00 h" in line and "1.00 h over the 1 units" in line


def test_training_that_stops_early_is_an_error(tmp_path: Path, monkeypatch) -> None:
    import subprocess

    import fly_g1_study.controls as controls

    cfg = replace(load("controls_smoke", ControlsConfig), runs_dir=str(tmp_path))
    monkeypatch.setattr(controls, "training_done", lambda cfg, unit: False)
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(a, 0))
    with pytest.raises(controls.ControlsError, match="stopped before its iterations"):
        controls.train(cfg, plan_units(cfg)[0], progress=False)


def test_trainer_threads_sleep_at_barriers(tmp_path: Path, monkeypatch) -> None:
    import subprocess

    import fly_g1_study.controls as controls

    cfg = replace(load("controls_smoke", ControlsConfig), runs_dir=str(tmp_path))
    seen: dict[str, str] = {}

    def fake_run(*a, **k):
        seen.update(k["env"])
        return subprocess.CompletedProcess(a, 0)

    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    monkeypatch.setattr(controls, "training_done", lambda cfg, unit: bool(seen))
    monkeypatch.setattr(subprocess, "run", fake_run)
    controls.train(cfg, plan_units(cfg)[0], progress=False)
    assert seen["OMP_WAIT_POLICY"] == "PASSIVE"
