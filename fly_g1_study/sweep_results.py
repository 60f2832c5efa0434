"""Results of a perturbation sweep: the table (``table.csv``, ``table.jsonl``), the figures
(``figures/sweep_<kind>.png``) and the report (``report.md``, ``report.html``) under the sweep directory.

One table row per (controller, kind, level) over every run of that level (all terrains, seeds, speeds, yaw
offsets, push directions and repeats): runs, successes, success rate with its Wilson score interval, and
the median E_v (velocity RMSE, m/s, of the runs where it is defined) with a percentile bootstrap interval
of the median (fixed generator seed, so the table is reproducible). The unperturbed baseline is kind
``none``; each kind's curve starts at it (at the kind's neutral value).
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_sim.perturbation import Perturbation
from fly_g1_study.sweep import BASELINE, KINDS, UNITS

COLUMNS: tuple[str, ...] = (
    "controller", "kind", "level", "unit", "runs", "successes", "success_rate", "success_low",
    "success_high", "ev_runs", "ev_median", "ev_low", "ev_high",
)  # fmt: skip
"""Columns of ``table.csv`` (``ev_*``: E_v in m/s; ``success_low/high``: the Wilson interval)."""


def z_value(confidence: float) -> float:
    """Two-sided standard normal quantile of ``confidence`` (e.g. 1.96 for 0.95)."""
    from statistics import NormalDist

    return NormalDist().inv_cdf(0.5 + confidence / 2.0)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (``successes`` of ``n``); (nan, nan) for n = 0."""
    if n <= 0:
        return math.nan, math.nan
    z = z_value(confidence)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_median(
    values: np.ndarray, confidence: float = 0.95, resamples: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """(median, low, high): the percentile bootstrap interval of the median of ``values``; nan when empty."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    medians = np.median(v[rng.integers(0, v.size, size=(int(resamples), v.size))], axis=1)
    a = (1.0 - confidence) / 2.0
    return float(np.median(v)), float(np.quantile(medians, a)), float(np.quantile(medians, 1.0 - a))


def neutral_level(kind: str) -> float:
    """The value of ``kind`` that changes nothing (Perturbation's default)."""
    return float(getattr(Perturbation(), kind))


def sweep_table(
    rows: list[dict[str, Any]], confidence: float = 0.95, resamples: int = 2000
) -> list[dict[str, Any]]:
    """One row per (controller, kind, level), ordered by controller (first seen), kind, level."""
    groups: dict[tuple[str, str, float], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["kind"], float(r["level"])), []).append(r)
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    order = {k: i for i, k in enumerate((BASELINE, *KINDS))}
    table = []
    for key in sorted(groups, key=lambda k: (controllers.index(k[0]), order.get(k[1], 99), k[2])):
        controller, kind, level = key
        sel = groups[key]
        n, k = len(sel), sum(bool(r["success"]) for r in sel)
        low, high = wilson_interval(k, n, confidence)
        ev = np.array([r["velocity_rmse"] for r in sel if r.get("velocity_rmse") is not None], dtype=float)
        med, ev_low, ev_high = bootstrap_median(ev, confidence, resamples)
        table.append(
            {
                "controller": controller,
                "kind": kind,
                "level": level,
                "unit": UNITS.get(kind, ""),
                "runs": n,
                "successes": k,
                "success_rate": k / n,
                "success_low": low,
                "success_high": high,
                "ev_runs": int(ev.size),
                "ev_median": med,
                "ev_low": ev_low,
                "ev_high": ev_high,
            }
        )
    return table


def write_table(table: list[dict[str, Any]], out: Path) -> tuple[Path, Path]:
    """``table.csv`` and ``table.jsonl`` under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, jsonl_path = out / "table.csv", out / "table.jsonl"
    with csv_path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows(table)
    jsonl_path.write_text("".join(json.dumps(row) + "\n" for row in table), encoding="utf-8")
    return csv_path, jsonl_path


def curve(table: list[dict[str, Any]], controller: str, kind: str) -> list[dict[str, Any]]:
    """The rows of ``kind`` for ``controller`` by level, with the baseline at the neutral level first
    (when the neutral value is not itself a level)."""
    rows = [r for r in table if r["controller"] == controller and r["kind"] == kind]
    base = [
        {**r, "kind": kind, "level": neutral_level(kind)}
        for r in table
        if r["controller"] == controller and r["kind"] == BASELINE
    ]
    if base and all(r["level"] != neutral_level(kind) for r in rows):
        rows = base + rows
    return sorted(rows, key=lambda r: r["level"])


def write_figures(table: list[dict[str, Any]], out: Path) -> dict[str, Path]:
    """One PNG per swept kind: success rate (Wilson band) and median E_v (bootstrap bars) against the
    level, a line per controller. Returns kind -> path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    controllers = list(dict.fromkeys(r["controller"] for r in table))
    kinds = [k for k in KINDS if any(r["kind"] == k for r in table)]
    paths: dict[str, Path] = {}
    for kind in kinds:
        fig, (ax_s, ax_e) = plt.subplots(1, 2, figsize=(10, 3.8))
        for c in controllers:
            rows = curve(table, c, kind)
            x = np.array([r["level"] for r in rows])
            rate = np.array([r["success_rate"] for r in rows])
            (line,) = ax_s.plot(x, rate, marker="o", label=c)
            lo = np.array([r["success_low"] for r in rows])
            hi = np.array([r["success_high"] for r in rows])
            ax_s.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2)
            ev = np.array([r["ev_median"] for r in rows], dtype=float)
            err = np.array(
                [
                    [m - r["ev_low"] for m, r in zip(ev, rows, strict=True)],
                    [r["ev_high"] - m for m, r in zip(ev, rows, strict=True)],
                ]
            )
            ax_e.errorbar(x, ev, yerr=err, marker="o", capsize=3, color=line.get_color(), label=c)
        unit = UNITS.get(kind, "")
        for ax in (ax_s, ax_e):
            ax.set_xlabel(f"{kind} [{unit}]")
            ax.grid(alpha=0.3)
        ax_s.set_ylim(-0.03, 1.03)
        ax_s.set_ylabel("success rate (Wilson interval)")
        ax_e.set_ylabel("median E_v [m/s] (bootstrap interval)")
        ax_s.legend()
        fig.suptitle(f"Perturbation sweep: {kind}")
        fig.tight_layout()
        path = out / f"sweep_{kind}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths[kind] = path
    return paths


def tolerated(table: list[dict[str, Any]], controller: str, kind: str, threshold: float = 0.5) -> str:
    """The unbroken range of levels of ``kind`` around its neutral level (the baseline) at each of which
    ``controller`` succeeds in at least ``threshold`` of the runs, as "low-high unit"; "none" when the
    baseline itself fails."""
    rows = curve(table, controller, kind)
    levels = [r["level"] for r in rows]
    neutral = neutral_level(kind)
    if neutral not in levels:
        return "none"
    ok = [r["success_rate"] >= threshold for r in rows]
    i = j = levels.index(neutral)
    if not ok[i]:
        return "none"
    while i > 0 and ok[i - 1]:
        i -= 1
    while j < len(rows) - 1 and ok[j + 1]:
        j += 1
    unit = UNITS.get(kind, "")
    return f"{levels[i]:g}-{levels[j]:g} {unit}" if i != j else f"{levels[i]:g} {unit}"


def _fmt(v: float, digits: int = 3) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def write_report(
    table: list[dict[str, Any]], figures: dict[str, Path], out: Path, facts: dict[str, Any]
) -> tuple[Path, Path]:
    """``report.md`` (figures linked) and ``report.html`` (self-contained) under ``out``; ``facts``: the
    plan's lines (runs, config, commit) shown at the top."""
    from fly_g1_study.report import STYLE, _html_table, _md_table

    controllers = list(dict.fromkeys(r["controller"] for r in table))
    kinds = [k for k in KINDS if any(r["kind"] == k for r in table)]
    head = ["Controller", *kinds]
    survive = [[c, *[tolerated(table, c, k) for k in kinds]] for c in controllers]
    detail_head = ["Controller", "kind", "level", "success", "rate [CI]", "median E_v m/s [CI]"]
    detail = [
        [
            r["controller"],
            r["kind"],
            f"{r['level']:g} {r['unit']}".strip(),
            f"{r['successes']}/{r['runs']}",
            f"{r['success_rate']:.2f} [{_fmt(r['success_low'], 2)}, {_fmt(r['success_high'], 2)}]",
            f"{_fmt(r['ev_median'])} [{_fmt(r['ev_low'])}, {_fmt(r['ev_high'])}]",
        ]
        for r in table
    ]
    intro = (
        f"{sum(r['runs'] for r in table)} runs; {facts.get('summary', '')}. Levels tolerated: the unbroken "
        "range around the unperturbed baseline in which every level succeeds in at least half of its runs."
    )
    md = ["# fly_g1 perturbation sweep", "", intro, "", "## Levels tolerated", "", _md_table(head, survive)]
    md += ["", "## Table", "", _md_table(detail_head, detail), "", "## Figures", ""]
    h = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>fly_g1 perturbation sweep</title>"
        f"<style>{STYLE}</style></head><body><h1>fly_g1 perturbation sweep</h1>",
        f"<p>{html.escape(intro)}</p><h2>Levels tolerated</h2>",
        _html_table(head, survive, "tolerated"),
        "<h2>Table</h2>",
        _html_table(detail_head, detail, "sweep"),
        "<h2>Figures</h2>",
    ]
    for kind, path in figures.items():
        md += [f"![{kind}]({os.path.relpath(path, out)})", ""]
        b64 = base64.b64encode(path.read_bytes()).decode("ascii")
        h.append(
            f'<figure><img alt="{kind}" src="data:image/png;base64,{b64}"><figcaption>{kind}</figcaption>'
        )
        h.append("</figure>")
    prov = [[k, str(v)] for k, v in facts.items() if k != "summary"]
    md += ["## Provenance", "", _md_table(["Item", "Value"], prov), ""]
    h += ["<h2>Provenance</h2>", _html_table(["Item", "Value"], prov, "provenance"), "</body></html>"]
    md_path, html_path = out / "report.md", out / "report.html"
    md_path.write_text("\n".join(md), encoding="utf-8")
    html_path.write_text("\n".join(h), encoding="utf-8")
    return md_path, html_path


def write_results(out: Path, confidence: float = 0.95, resamples: int = 2000) -> dict[str, Any]:
    """Table, figures and report of the sweep directory ``out`` (from its ``results.jsonl`` and
    ``plan.json``); returns their paths and the table."""
    from fly_g1_study.records import read_jsonl

    rows = read_jsonl(out / "results.jsonl")
    if not rows:
        raise ValueError(f"{out}: no results.jsonl rows (run the sweep first)")
    plan = json.loads((out / "plan.json").read_text()) if (out / "plan.json").is_file() else {}
    table = sweep_table(rows, confidence, resamples)
    csv_path, jsonl_path = write_table(table, out)
    figures = write_figures(table, out / "figures")
    cfg = plan.get("config", {})
    facts = {
        "summary": f"{len(rows)} of {len(plan.get('runs', rows))} planned runs done",
        "commit": plan.get("commit", ""),
        "checkpoints": "; ".join(
            f"{k}: {v.get('path', '')} {v.get('sha256', '')[:12]}"
            for k, v in plan.get("checkpoints", {}).items()
        ),
        "terrains": ", ".join(f"{t['name']}" for t in cfg.get("terrains", [])),
        "speeds": cfg.get("speeds", ""),
        "yaw_offsets": cfg.get("yaw_offsets", ""),
        "policy_calls": cfg.get("policy_calls", "config/protocol.yaml"),
        "confidence": confidence,
    }
    md_path, html_path = write_report(table, figures, out, facts)
    return {
        "table": table,
        "csv": csv_path,
        "jsonl": jsonl_path,
        "figures": figures,
        "md": md_path,
        "html": html_path,
    }
