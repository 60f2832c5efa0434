"""``fly-g1 sweep``: config, plan, statistics, outputs and resume (config/sweep_smoke.yaml: short runs)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from fly_g1_sim.config import ConfigError, config_dir
from fly_g1_sim.perturbation import Perturbation
from fly_g1_sim.typed_config import load
from fly_g1_study.schemas import SweepConfig
from fly_g1_study.sweep import BASELINE, KINDS, plan_sweep, random_terrain_seeds
from fly_g1_study.sweep_cli import main as sweep_main
from fly_g1_study.sweep_results import bootstrap_median, wilson_interval

SMOKE = "sweep_smoke"


def _results(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("perturbation: {}\n", "perturbation"),
        ("perturbations:\n  pushes: [1.0]\n", "perturbations.pushes"),
        ("terrains:\n  - {name: flat, seed: [1]}\n", "terrains[0].seed"),
    ],
)
def test_sweep_config_rejects_unknown_keys(tmp_path: Path, extra: str, key: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("base: sweep\n" + extra)
    with pytest.raises(ConfigError, match=re.escape(f"unknown key '{key}'")):
        load(path, SweepConfig)


def test_shipped_sweep_configs_load_and_the_full_one_has_a_thousand_episodes() -> None:
    for name in ("sweep", SMOKE):
        assert isinstance(load(name), SweepConfig), name
    assert len(plan_sweep(load("sweep"))) >= 1000


def test_the_plan_varies_one_kind_at_a_time_over_every_condition_plus_the_baseline() -> None:
    cfg = load("sweep")
    runs = plan_sweep(cfg)
    pert = cfg.perturbations
    levels = (
        1
        + sum(len(getattr(pert, k)) for k in KINDS)
        + len(pert.push_impulse) * (len(pert.push.directions) - 1)
    )
    seeds = sum(len(t.seeds) + t.random_seeds for t in cfg.terrains)
    conditions = seeds * len(cfg.speeds) * len(cfg.yaw_offsets) * cfg.repeats
    assert len(runs) == len(cfg.controllers) * conditions * levels
    default = Perturbation()
    push_fields = {"push_impulse", "push_direction", "push_time", "push_duration"}
    for r in runs:
        changed = {f for f in vars(default) if getattr(r.perturbation, f) != getattr(default, f)}
        if r.kind == BASELINE:
            assert r.perturbation.is_none
        elif r.kind == "push_impulse":
            assert "push_impulse" in changed and changed <= push_fields
        else:
            assert changed == {r.kind} and getattr(r.perturbation, r.kind) == r.level


def test_random_terrain_seeds_are_reproducible_and_differ_per_terrain() -> None:
    a, b = random_terrain_seeds("rough", 5, 0), random_terrain_seeds("rough", 5, 0)
    assert a == b and all(1 <= s < 2**31 for s in a) and len(set(a)) == 5
    assert random_terrain_seeds("discrete_steps", 5, 0) != a and random_terrain_seeds("rough", 5, 1) != a


def test_wilson_interval_matches_known_values_and_bootstrap_brackets_the_median() -> None:
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    med, low, high = bootstrap_median([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7], resamples=500)
    assert med == pytest.approx(0.4) and low < med < high
    assert bootstrap_median([0.3, 0.3, 0.3]) == (0.3, 0.3, 0.3)


def test_a_tiny_sweep_writes_table_and_figures_and_resumes_without_rerunning(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    assert sweep_main([SMOKE, "--out", str(out), "--no-progress"]) == 0
    planned = plan_sweep(load(SMOKE))
    rows = _results(out)
    assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in planned)
    assert all(r["steps"] <= 25 and r["policy_calls"] == 25 for r in rows)
    table = [json.loads(line) for line in (out / "table.jsonl").read_text().splitlines()]
    header = (out / "table.csv").read_text().splitlines()[0].split(",")
    assert {"controller", "kind", "level", "success_low", "success_high", "ev_low", "ev_high"} <= set(header)
    assert {(t["controller"], t["kind"]) for t in table} == {
        (c, k) for c in ("t_graph", "reference") for k in (BASELINE, "push_impulse", "payload_mass")
    }
    for kind in ("push_impulse", "payload_mass"):
        png = out / "figures" / f"sweep_{kind}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"figures/sweep_{kind}.png" in (out / "report.md").read_text()
    before = (out / "results.jsonl").read_bytes()
    assert sweep_main([SMOKE, "--out", str(out), "--no-progress"]) == 0
    assert (out / "results.jsonl").read_bytes() == before  # every run done: nothing played again
    lines = before.decode().splitlines(keepends=True)
    dropped = json.loads(lines[2])["run_id"]
    (out / "results.jsonl").write_text("".join(lines[:2] + lines[3:]))
    assert sweep_main([SMOKE, "--out", str(out), "--no-progress"]) == 0
    again = _results(out)
    assert [r["run_id"] for r in again] == [json.loads(x)["run_id"] for x in lines[:2] + lines[3:]] + [
        dropped
    ]
    old = json.loads(lines[2])
    new = again[-1]
    assert {k: v for k, v in new.items() if k != "wall_s"} == {k: v for k, v in old.items() if k != "wall_s"}


def test_a_push_that_is_too_hard_ends_the_episode(tmp_path: Path) -> None:
    variant = tmp_path / "hard.yaml"
    variant.write_text(
        f"base: {SMOKE}\npolicy_calls: 60\nbaseline: false\n"
        "perturbations: {push_impulse: [150.0], payload_mass: []}\n"
    )
    out = tmp_path / "hard"
    assert sweep_main([str(variant), "--out", str(out), "--no-progress"]) == 0
    rows = _results(out)
    assert sorted(r["controller"] for r in rows) == ["reference", "t_graph"]
    for row in rows:  # 4.4 m/s from a 150 N s push on ~34 kg
        assert row["terminated"] and not row["success"] and row["termination_time"] > 0.2


def test_a_resumed_sweep_refuses_another_plan(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    assert sweep_main([SMOKE, "--out", str(out), "--no-progress", "--limit", "1"]) == 0
    assert len(_results(out)) == 1
    other = tmp_path / "other.yaml"
    other.write_text(f"base: {SMOKE}\nspeeds: [0.3]\n")
    with pytest.raises(ConfigError, match="plans other runs"):
        sweep_main([str(other), "--out", str(out), "--no-progress"])


def test_smoke_config_is_a_variant_of_the_shipped_sweep() -> None:
    text = (config_dir() / f"{SMOKE}.yaml").read_text()
    assert "base: sweep" in text


@pytest.mark.ray
@pytest.mark.slow
def test_a_sweep_on_ray_writes_the_local_sweeps_rows(tmp_path: Path) -> None:
    """A head of 1 CPU started on 127.0.0.1 for the sweep and stopped after it (fly_g1_study.ray_executor)."""
    from test_support.requires import require_module

    require_module("ray")  # skipped without Ray, failed under CI=true
    local, ray = tmp_path / "local", tmp_path / "ray"
    assert sweep_main([SMOKE, "--out", str(local), "--no-progress"]) == 0
    assert sweep_main([SMOKE, "--out", str(ray), "--no-progress", "--executor", "ray", "--workers", "1"]) == 0

    def rows(out: Path) -> dict[str, dict]:
        return {r["run_id"]: {k: v for k, v in r.items() if k != "wall_s"} for r in _results(out)}

    assert rows(ray) == rows(local)
    assert (ray / "table.csv").read_text() == (local / "table.csv").read_text()


def test_tolerated_levels_are_the_unbroken_range_around_the_baseline() -> None:
    from fly_g1_study.sweep_results import tolerated

    def row(kind: str, level: float, rate: float) -> dict:
        return {"controller": "c", "kind": kind, "level": level, "success_rate": rate}

    table = [row(BASELINE, 0.0, 1.0)] + [
        row("friction_scale", lv, r)
        for lv, r in ((0.2, 0.0), (0.5, 1.0), (0.75, 0.6), (1.5, 0.4), (2.0, 1.0))
    ]
    table += [row("payload_mass", 5.0, 0.0)]
    assert tolerated(table, "c", "friction_scale") == "0.5-1 x nominal"  # 2.0 succeeds, but beyond a gap
    assert tolerated(table, "c", "payload_mass") == "0 kg"
    assert tolerated([row(BASELINE, 0.0, 0.0), row("payload_mass", 5.0, 1.0)], "c", "payload_mass") == "none"
