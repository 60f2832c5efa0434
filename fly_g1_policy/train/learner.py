"""The learning step: masked MSE between the student's and the teacher's raw actions, truncated BPTT.

A batch is a set of whole episodes (padded to the longest, with a validity mask). The torch module runs
each episode from the zero state, as deployment does, over the recorded observations; every ``bptt`` calls
the loss of the chunk is back-propagated, one Adam step is taken, the Dale/support constraint is
re-projected (:meth:`TGraphModel.project_`) and the carried (beta, h) are detached. alpha stays inside its
bounds by construction (sigmoid parametrisation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from fly_g1_policy.model import GRUCoreModel, TGraphModel


@dataclass
class Batch:
    """p (T, B, 82), labels (T, B, 15), mask (T, B) as float32 tensors (time-major)."""

    p: torch.Tensor
    labels: torch.Tensor
    mask: torch.Tensor

    @property
    def samples(self) -> int:
        return int(self.mask.sum().item())


def make_batch(episodes: list[tuple[np.ndarray, np.ndarray]]) -> Batch:
    """Pad (p (T_i, 82), labels (T_i, 15)) episodes into one time-major batch."""
    t_max = max(len(p) for p, _ in episodes)
    b = len(episodes)
    p = np.zeros((t_max, b, episodes[0][0].shape[1]), np.float32)
    y = np.zeros((t_max, b, episodes[0][1].shape[1]), np.float32)
    m = np.zeros((t_max, b), np.float32)
    for i, (pi, yi) in enumerate(episodes):
        p[: len(pi), i], y[: len(yi), i], m[: len(pi), i] = pi, yi, 1.0
    return Batch(torch.from_numpy(p), torch.from_numpy(y), torch.from_numpy(m))


@dataclass
class UpdateStats:
    """Mean loss (per valid call and action entry), Adam steps taken and samples used."""

    loss: float
    steps: int
    samples: int
    grad_norm: float


def tbptt_update(
    model: TGraphModel | GRUCoreModel,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    bptt: int,
    grad_clip: float,
) -> UpdateStats:
    """One pass over ``batch`` with an optimiser step every ``bptt`` calls.

    Each chunk of ``bptt`` calls is one :meth:`forward_sequence` of the episodes still running at its
    start (an episode whose mask has ended carries no label for the rest of the batch, so dropping it
    changes no loss or gradient)."""
    t_max, b = batch.mask.shape
    beta, h = model.zero_state(b)
    rows = torch.arange(b)
    total, weight, steps, gnorm = 0.0, 0.0, 0, 0.0
    for start in range(0, t_max, bptt):
        stop = min(t_max, start + bptt)
        live = batch.mask[start, rows] > 0
        if not bool(live.all()):
            rows, beta, h = rows[live], beta[live], h[live]
        mask = batch.mask[start:stop, rows]
        n_valid = float(mask.sum())
        if n_valid == 0:
            break
        a, beta, h, _ = model.forward_sequence(batch.p[start:stop, rows], None, beta, h)
        err = (((a - batch.labels[start:stop, rows]) ** 2).mean(dim=2) * mask).sum()
        loss = err / n_valid
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        gnorm += float(torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip))
        optimizer.step()
        model.project_()
        beta, h = beta.detach(), h.detach()
        total += float(err.detach())
        weight += n_valid
        steps += 1
    return UpdateStats(
        loss=total / max(weight, 1.0), steps=steps, samples=int(weight), grad_norm=gnorm / max(steps, 1)
    )
