"""R1 training curves (``curves.png``): reward, success and curriculum level per terrain, throughput, and
(from try 10 on) success by rollout physics and the episodes' final yaw drift."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _smooth(values: list[float], k: int = 10) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.size < k:
        return v
    out = np.full(v.size, np.nan)
    for i in range(v.size):
        w = v[max(0, i - k + 1) : i + 1]
        w = w[np.isfinite(w)]
        out[i] = w.mean() if w.size else np.nan
    return out


def plot_rl_curves(path: Path, log: list[dict[str, Any]], terrains: list[str]) -> None:
    """Six panels over iterations: reward per call and noise std; episode success per terrain (smoothed
    over 50 iterations: a terrain ends a few episodes per iteration at most); curriculum level per
    terrain; rollout throughput (policy calls/s); success at the contract's vs the training physics; mean
    |yaw drift| at the episode end (both smoothed over 50; empty for logs from before these columns)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not log:
        return
    it = [r["iteration"] for r in log]
    fig, ax = plt.subplots(2, 3, figsize=(17, 7))
    ax[0, 0].plot(it, [r["reward_per_call"] for r in log], label="reward per call")
    tw = ax[0, 0].twinx()
    tw.plot(it, [r["noise_std"] for r in log], color="tab:gray", ls="--", label="noise std")
    tw.set_ylabel("noise std (raw action)")
    ax[0, 0].set_title("Reward")
    ax[0, 0].set_xlabel("iteration")
    for t in terrains:
        ax[0, 1].plot(it, _smooth([r.get(f"success_{t}", np.nan) for r in log], 50), label=t)
        ax[1, 0].plot(it, [r[f"level_{t}"] for r in log], label=t)
    ax[0, 1].set_title("Training-episode success (at the current level)")
    ax[0, 1].set_ylim(-0.05, 1.05)
    ax[0, 1].legend(fontsize=7)
    ax[1, 0].set_title("Curriculum level index")
    ax[1, 0].legend(fontsize=7)
    ax[1, 1].plot(it, [r["steps_per_s"] for r in log])
    ax[1, 1].set_title("Rollout throughput (policy calls / s)")
    for key, label in (("success_contract", "1 ms x 20 (contract)"), ("success_train_physics", "training")):
        ax[0, 2].plot(it, _smooth([r.get(key, np.nan) for r in log], 50), label=label)
    ax[0, 2].set_title("Training-episode success by rollout physics")
    ax[0, 2].set_ylim(-0.05, 1.05)
    ax[0, 2].legend(fontsize=7)
    ax[1, 2].plot(it, _smooth([r.get("abs_yaw_drift", np.nan) for r in log], 50))
    ax[1, 2].set_title("|yaw drift| at the episode end (rad)")
    for a in ax.ravel():
        a.set_xlabel("iteration")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
