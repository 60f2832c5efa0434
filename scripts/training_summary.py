"""Print the shipped checkpoint's training stages (runs/*/state.pt) as one table: ``make train``'s four,
then ``make train-student-r1``'s three.

Columns: iterations, samples, gradient steps, wall time split, last loss and best evaluation.
Run: ``python scripts/training_summary.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

STAGES = (
    # make train: from the fastsac walker
    "t_graph",
    "t_graph_takeover",
    "t_graph_refine",
    "t_graph_phase",
    # make train-student-r1: from R1
    "t_graph_r1",
    "t_graph_r1_focus",
    "t_graph_r1_refine",
)


def main() -> int:
    root = Path(__file__).resolve().parents[1] / "runs"
    total = {"samples": 0, "grad": 0, "wall": 0.0, "roll": 0.0, "learn": 0.0, "eval": 0.0}
    print(
        f"{'stage':<18}{'iter':>6}{'samples':>10}{'grad':>7}{'wall s':>8}{'roll s':>8}{'learn s':>8}"
        f"{'eval s':>8}{'last loss':>10}  best evaluation"
    )
    for name in STAGES:
        path = root / name / "state.pt"
        if not path.exists():
            print(f"{name:<18} (no state)")
            continue
        s = torch.load(path, map_location="cpu", weights_only=False)["state"]
        best = s["best"]["summary"] if s.get("best") else None
        best_txt = (
            f"{best['successes']}/{best['conditions']} successes, E_v {best['mean_velocity_rmse']:.3f}"
            f" (iteration {s['best']['iteration']})"
            if best
            else "-"
        )
        loss = s["log"][-1]["loss"] if s["log"] else float("nan")
        print(
            f"{name:<18}{s['iteration']:>6}{s['samples_collected']:>10}{s['gradient_steps']:>7}"
            f"{s['wall_total_s']:>8.0f}{s['wall_rollout_s']:>8.0f}{s['wall_learn_s']:>8.0f}"
            f"{s['wall_eval_s']:>8.0f}{loss:>10.4f}  {best_txt}"
        )
        total["samples"] += s["samples_collected"]
        total["grad"] += s["gradient_steps"]
        total["wall"] += s["wall_total_s"]
        total["roll"] += s["wall_rollout_s"]
        total["learn"] += s["wall_learn_s"]
        total["eval"] += s["wall_eval_s"]
    print(
        f"{'total':<18}{'':>6}{total['samples']:>10}{total['grad']:>7}{total['wall']:>8.0f}"
        f"{total['roll']:>8.0f}{total['learn']:>8.0f}{total['eval']:>8.0f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
