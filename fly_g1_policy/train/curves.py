"""Training logs as files: ``log.csv`` (per iteration), ``eval.csv`` (per evaluation) and ``curves.png``."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rows with the union of their keys as columns (first row's order first)."""
    if not rows:
        return
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def plot_curves(path: Path, log: list[dict[str, Any]], evals: list[dict[str, Any]]) -> None:
    """Loss and teacher share per iteration; evaluation successes and survival per evaluation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    if log:
        it = [r["iteration"] for r in log]
        ax1.semilogy(it, [r["loss"] for r in log], label="distillation loss (MSE, raw action)")
        ax1.set_xlabel("iteration")
        ax1.set_ylabel("loss")
        twin = ax1.twinx()
        twin.plot(it, [r["beta"] for r in log], color="tab:gray", ls="--", label="teacher share beta")
        twin.set_ylabel("beta")
        twin.set_ylim(-0.05, 1.05)
        ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title("Distillation loss")
    if evals:
        it = [r["iteration"] for r in evals]
        ax2.plot(it, [r["successes"] for r in evals], "o-", label="successes")
        ax2.plot(it, [r["mean_survival_s"] for r in evals], "s-", label="mean survival (s)")
        ax2.set_xlabel("iteration")
        ax2.legend(fontsize=8)
    ax2.set_title("Student alone on the evaluation set")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
