"""Average R1 run states (``state.pt`` copies of one run) into one state (weight averaging over snapshots).

The actor's floating-point tensors are the mean of the inputs'; a residual run's frozen base
(``base.*``) and its ``residual_base`` record must be the same in every input, so the average is the same
frozen R1 plus the mean residual. Everything else (critic, optimiser, counters, log) is the last input's,
and the state's ``lineage`` gains one entry naming every input by file name, iteration and sha256. Export
the result like any state: ``scripts/export_states.sh CONFIG OUT_DIR avg.pt``, then rank it with the others
by ``python -m fly_g1_policy.rl.select``.

Usage: ``python -m fly_g1_policy.rl.average --out avg.pt runs/r1_residual/snapshots/state-*.pt``.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path
from typing import Any

import torch

FROZEN_PREFIX = "base."
"""Actor keys of a residual run's frozen R1: equal in every input, kept as they are."""


class AverageError(ValueError):
    """Inputs that cannot be averaged (other runs, other architectures, a changed frozen base)."""


def average_actors(actors: list[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    """The mean of ``actors`` (state dicts of one architecture) over their floating-point tensors; the
    ``base.*`` tensors must be equal in all inputs (:class:`AverageError` otherwise)."""
    if not actors:
        raise AverageError("nothing to average")
    first = actors[0]
    for k, actor in enumerate(actors[1:], start=1):
        if actor.keys() != first.keys():
            raise AverageError(f"input {k} has other actor tensors than input 0")
        for name, t in actor.items():
            if t.shape != first[name].shape:
                raise AverageError(
                    f"input {k}: {name} has shape {tuple(t.shape)}, not {tuple(first[name].shape)}"
                )
            if name.startswith(FROZEN_PREFIX) and not torch.equal(t, first[name]):
                raise AverageError(f"input {k}: the frozen base differs from input 0's ({name})")
    out: dict[str, torch.Tensor] = {}
    for name, t in first.items():
        if name.startswith(FROZEN_PREFIX) or not t.is_floating_point():
            out[name] = t.clone()
        else:
            out[name] = torch.stack([a[name].to(torch.float64) for a in actors]).mean(dim=0).to(t.dtype)
    return out


def average_states(paths: list[Path]) -> dict[str, Any]:
    """The averaged state of ``paths`` (``state.pt`` files of one run, same config digest)."""
    blobs = [torch.load(p, map_location="cpu", weights_only=False) for p in paths]
    if not blobs:
        raise AverageError("nothing to average")
    digests = {b.get("digest") for b in blobs}
    if len(digests) != 1:
        raise AverageError(
            f"the inputs come from runs with different configs (digests {sorted(map(str, digests))})"
        )
    bases = [b.get("residual_base") for b in blobs]
    if any(b != bases[0] for b in bases):
        raise AverageError("the inputs continue different frozen bases (residual_base differs)")
    out = dict(blobs[-1])
    out["actor"] = average_actors([b["actor"] for b in blobs])
    out["lineage"] = [
        *blobs[-1].get("lineage", []),
        {
            "averaged": [
                {"state": p.name, "iteration": int(b["iteration"]), "sha256": _sha256(p)}
                for p, b in zip(paths, blobs, strict=True)
            ]
        },
    ]
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fly_g1_policy.rl.average",
        description="Average the actors of R1 run states (state.pt copies of one run) into one state.pt.",
    )
    ap.add_argument("states", nargs="+", type=Path, help="state.pt files of one run (e.g. its snapshots)")
    ap.add_argument("--out", type=Path, required=True, help="the averaged state.pt to write")
    args = ap.parse_args(argv)
    missing = [str(p) for p in args.states if not p.is_file()]
    if missing:
        print(f"error: no such state file: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        state = average_states(args.states)
    except AverageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(state, args.out)
    print(
        f"{args.out}: mean actor of {len(args.states)} states (iterations "
        f"{', '.join(str(e['iteration']) for e in state['lineage'][-1]['averaged'])})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
