"""The controls table and learning curves from the units' summaries (``<models_dir>/<unit>.summary.json``).

Per arm, seeds pooled: successes on the study's conditions and on unseen seeds with Wilson intervals over
the pooled episodes; flat E_v, reset fall times, the motor-state (HV) and body-input probe deltas as
medians with percentile-bootstrap intervals over the pooled per-condition (per-probe) values; per seed the
same numbers without intervals. Writes ``controls.csv``, ``controls.md`` and ``controls_curves.png``.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from fly_g1_study.sweep_results import bootstrap_median, wilson_interval

COLUMNS: tuple[str, ...] = (
    "arm", "seeds", "success", "conditions", "success_low", "success_high", "unseen", "unseen_episodes",
    "survival_s", "survival_low", "survival_high", "progress", "progress_low", "progress_high",
    "flat_ev", "flat_ev_low", "flat_ev_high", "reset_success", "reset_fall_s", "reset_fall_low",
    "reset_fall_high", "hv_delta", "hv_low", "hv_high", "prop_delta", "prop_low", "prop_high",
    "final_loss", "samples", "gradient_steps", "cpu_h",
)  # fmt: skip
"""Columns of ``controls.csv`` (one row per arm; E_v in m/s, fall times in s, CPU in hours)."""


def load_summaries(models_dir: Path) -> list[dict[str, Any]]:
    """Every ``*.summary.json`` of ``models_dir`` (sorted by file name)."""
    return [json.loads(p.read_text()) for p in sorted(Path(models_dir).glob("*.summary.json"))]


def _final_loss(unit: dict[str, Any], last: int = 5) -> float:
    """Mean training label loss of the unit's last ``last`` iterations (nan without a loss curve)."""
    loss = [v for _, v in unit.get("loss", [])][-last:]
    return float(np.mean(loss)) if loss else math.nan


def _pooled(units: list[dict[str, Any]], key: str, pick: Any) -> np.ndarray:
    return np.asarray([v for u in units for v in pick(u["study"][key])], dtype=np.float64)


def arm_row(units: list[dict[str, Any]], confidence: float = 0.95, resamples: int = 2000) -> dict[str, Any]:
    """One arm's row of the table from its units (one per seed)."""
    ok = sum(sum(u["study"]["success"].values()) for u in units)
    n = sum(len(u["study"]["success"]) for u in units)
    lo, hi = wilson_interval(ok, n, confidence)
    surv = bootstrap_median(_pooled(units, "survival_s", list), confidence, resamples)
    prog = bootstrap_median(_pooled(units, "progress", list), confidence, resamples)
    ev = bootstrap_median(_pooled(units, "flat_ev", lambda v: [e for _, e in v]), confidence, resamples)
    fall = bootstrap_median(_pooled(units, "reset_fall_s", list), confidence, resamples)
    hv = bootstrap_median(_pooled(units, "hv_delta", list), confidence, resamples)
    prop = bootstrap_median(_pooled(units, "prop_delta", list), confidence, resamples)
    return {
        "arm": units[0]["arm"],
        "label": units[0]["label"],
        "seeds": [u["seed"] for u in units],
        "success": ok, "conditions": n, "success_low": lo, "success_high": hi,
        "unseen": sum(u["unseen"]["successes"] for u in units),
        "unseen_episodes": sum(u["unseen"]["episodes"] for u in units),
        "survival_s": surv[0], "survival_low": surv[1], "survival_high": surv[2],
        "progress": prog[0], "progress_low": prog[1], "progress_high": prog[2],
        "flat_ev": ev[0], "flat_ev_low": ev[1], "flat_ev_high": ev[2],
        "reset_success": sum(int(u["study"]["headline"]["ResetSuccess"]) for u in units),
        "reset_fall_s": fall[0], "reset_fall_low": fall[1], "reset_fall_high": fall[2],
        "hv_delta": hv[0], "hv_low": hv[1], "hv_high": hv[2],
        "prop_delta": prop[0], "prop_low": prop[1], "prop_high": prop[2],
        "samples": [u["training"]["samples_collected"] for u in units],
        "gradient_steps": [u["training"]["gradient_steps"] for u in units],
        "final_loss": float(np.mean([_final_loss(u) for u in units])),
        "cpu_h": sum(float(u["training"].get("cpu_s", math.nan)) for u in units) / 3600.0,
        "per_seed": [
            {"seed": u["seed"], "success": sum(u["study"]["success"].values()),
             "unseen": u["unseen"]["successes"], "pick_iteration": u["checkpoint"]["iteration"],
             "loss": u.get("loss", []),
             "curve": [(c["samples_collected"], c["successes"], c["episodes"], c["mean_progress"])
                       for c in u["curve"]]}
            for u in units
        ],
    }  # fmt: skip


def controls_table(summaries: list[dict[str, Any]], arm_order: list[str], confidence: float = 0.95,
                   resamples: int = 2000) -> list[dict[str, Any]]:  # fmt: skip
    """Rows of the arms that have summaries, in ``arm_order`` (arms without any are left out)."""
    by_arm: dict[str, list[dict[str, Any]]] = {}
    for s in summaries:
        by_arm.setdefault(s["arm"], []).append(s)
    return [arm_row(sorted(by_arm[a], key=lambda u: u["seed"]), confidence, resamples)
            for a in arm_order if a in by_arm]  # fmt: skip


def _joined(values: list[int]) -> str:
    return "/".join(map(str, sorted(set(values))))


def _f(v: float, digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def table_cells(table: list[dict[str, Any]], confidence: float = 0.95) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the table as text cells (intervals in brackets)."""
    pct = round(100 * confidence)
    header = [
        "arm", "seeds", f"63-condition successes ({pct} % CI of the rate)", "unseen seeds",
        "median survival [s]", "median progress", "flat E_v median [m/s]",
        "h = 0: successes, median fall [s]", "HV delta median", "body-input delta median",
        "label loss, last 5 iterations", "samples / gradient steps per seed", "CPU-h (training)",
    ]  # fmt: skip

    def ci(key: str, low: str, high: str, digits: int = 2) -> str:
        return f"{_f(r[key], digits)} [{_f(r[low], digits)}, {_f(r[high], digits)}]"

    rows = []
    for r in table:
        per = ", ".join(f"s{p['seed']}: {p['success']}" for p in r["per_seed"])
        rows.append([
            r["label"], str(len(r["seeds"])),
            f"{r['success']}/{r['conditions']} [{_f(r['success_low'])}, {_f(r['success_high'])}] ({per})",
            f"{r['unseen']}/{r['unseen_episodes']}",
            ci("survival_s", "survival_low", "survival_high"),
            ci("progress", "progress_low", "progress_high"),
            ci("flat_ev", "flat_ev_low", "flat_ev_high", 3),
            f"{r['reset_success']}, " + ci("reset_fall_s", "reset_fall_low", "reset_fall_high"),
            ci("hv_delta", "hv_low", "hv_high"), ci("prop_delta", "prop_low", "prop_high"),
            _f(r["final_loss"], 4),
            f"{_joined(r['samples'])} / {_joined(r['gradient_steps'])}",
            _f(r["cpu_h"]),
        ])  # fmt: skip
    return header, rows


def cpu_line(summaries: list[dict[str, Any]]) -> str:
    """Total CPU time of the units: training (every unit) and validation + evaluation (where measured)."""
    train = sum(float(u["training"].get("cpu_s", 0.0)) for u in summaries)
    measured = [u for u in summaries if u.get("evaluation_cpu_s")]
    evaluation = sum(sum(u["evaluation_cpu_s"].values()) for u in measured)
    return (
        f"CPU time of {len(summaries)} units: training {train / 3600:.2f} h; validation + evaluation "
        f"{evaluation / 3600:.2f} h over the {len(measured)} units that recorded it."
    )


def unit_cells(summaries: list[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """(header, rows): one row per unit (samples, pick, validation progress per snapshot, CPU minutes)."""
    header = [
        "unit", "samples", "gradient steps", "pick (iteration)", "validation successes per snapshot",
        "validation mean progress per snapshot", "training CPU-min", "validation + evaluation CPU-min",
    ]  # fmt: skip
    rows = []
    for u in sorted(summaries, key=lambda v: v["unit"]):
        curve = u["curve"]
        evaluation = sum(u.get("evaluation_cpu_s", {}).values()) if u.get("evaluation_cpu_s") else math.nan
        rows.append([
            u["unit"], str(u["training"]["samples_collected"]), str(u["training"]["gradient_steps"]),
            str(u["checkpoint"]["iteration"]),
            " / ".join(f"{c['successes']}/{c['episodes']}" for c in curve),
            " / ".join(_f(c["mean_progress"]) for c in curve),
            _f(float(u["training"].get("cpu_s", math.nan)) / 60.0, 1), _f(evaluation / 60.0, 1),
        ])  # fmt: skip
    return header, rows


def markdown(table: list[dict[str, Any]], confidence: float = 0.95) -> str:
    """The table as Markdown."""
    from fly_g1_study.report import _md_table

    return _md_table(*table_cells(table, confidence)) + "\n"


def write_csv(table: list[dict[str, Any]], path: Path) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in table:
            w.writerow([json.dumps(r[c]) if isinstance(r[c], list) else r[c] for c in COLUMNS])
    return path


def plot_curves(table: list[dict[str, Any]], path: Path) -> Path:
    """Validation success rate, validation mean progress and the training label loss (MSE of the raw
    actions, mean of 5 iterations) against training samples; one colour per arm, one line per seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.2))
    for i, r in enumerate(table):
        colour = f"C{i}"
        for j, p in enumerate(r["per_seed"]):
            pts = [(s, ok / n, prog) for s, ok, n, prog in p["curve"] if s is not None]
            if not pts:
                continue
            xs, rate, prog = zip(*pts, strict=True)
            style = {"marker": "o", "color": colour, "linestyle": "-" if j == 0 else "--"}
            axes[0].plot(xs, rate, label=r["label"] if j == 0 else None, **style)
            axes[1].plot(xs, prog, **style)
            if len(p["loss"]) >= 5:
                loss = np.asarray(p["loss"], dtype=np.float64)
                smooth = np.convolve(loss[:, 1], np.ones(5) / 5.0, mode="valid")
                axes[2].plot(loss[4:, 0], smooth, color=colour, linestyle=style["linestyle"])
    names = ("validation success rate", "validation mean progress (capped at 1)", "training label loss")
    for ax, name in zip(axes, names, strict=True):
        ax.set_xlabel("training samples (labelled policy calls)")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:.0f}k"))
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-0.02, 1.02)
    axes[2].set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle(
        "Resource-matched controls: learning curves (solid seed 0, dashed seed 1; loss: mean of 5 iterations)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_report(models_dir: Path, out: Path, arm_order: list[str], confidence: float = 0.95,
                 resamples: int = 2000) -> dict[str, Any]:  # fmt: skip
    """controls.csv, controls.md, controls.html (self-contained) and controls_curves.png in ``out`` from the
    summaries in ``models_dir``."""
    import base64

    from fly_g1_study.report import STYLE, _html_table

    out.mkdir(parents=True, exist_ok=True)
    summaries = load_summaries(models_dir)
    table = controls_table(summaries, arm_order, confidence, resamples)
    if not table:
        raise FileNotFoundError(f"no *.summary.json in {models_dir}: run the controls' units first")
    figure = plot_curves(table, out / "controls_curves.png")
    md = out / "controls.md"
    cpu = cpu_line(summaries)
    title = "# Resource-matched controls"
    from fly_g1_study.report import _md_table

    units = _md_table(*unit_cells(summaries))
    body = f"{markdown(table, confidence)}\n{cpu}\n\n## Units\n\n{units}\n"
    md.write_text(f"{title}\n\n{body}\n![Learning curves]({figure.name})\n")
    b64 = base64.b64encode(figure.read_bytes()).decode("ascii")
    page = out / "controls.html"
    page.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>fly_g1 resource-matched controls</title>"
        f"<style>{STYLE}</style></head><body><h1>Resource-matched controls</h1>"
        f"{_html_table(*table_cells(table, confidence), 'controls')}<p>{cpu}</p><h2>Units</h2>"
        f"{_html_table(*unit_cells(summaries), 'units')}"
        f'<figure><img alt="learning curves" src="data:image/png;base64,{b64}"></figure></body></html>\n'
    )
    return {"table": table, "csv": write_csv(table, out / "controls.csv"), "md": md, "html": page,
            "figure": figure}  # fmt: skip
