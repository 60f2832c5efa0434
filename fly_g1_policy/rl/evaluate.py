"""Evaluate an R1 or student checkpoint on the study's conditions: ``python -m fly_g1_policy.rl.evaluate``.

Every terrain x speed x yaw offset of the protocol (63 conditions) on the evaluation instances, and on
``--unseen`` other seeds of each random terrain (rough, discrete_steps; the other five are fixed geometry
that no seed changes), with the R1 controller or (``--controller t_graph``) the distilled student, through
the shared headless runner (termination, success and E_v of
:mod:`fly_g1_sim.episode`): the contract's 1 ms x 20 physics by default, or the training timestep
(``--physics train``) to measure what the coarser training physics changes. Prints successes per terrain
and writes one JSON row per episode.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from fly_g1_policy.controllers import CHECKPOINT_KINDS

_WORKER: dict[str, Any] = {}
Condition = tuple[str, int | None, float, float]
UNSEEN = 3
"""Default unseen seeds per random terrain."""
FIRST_UNSEEN_SEED = 5000
"""Default first unseen seed (training draws rl.yaml ``episode.terrain_seeds``)."""
CONTROLLERS = CHECKPOINT_KINDS
"""Controller kinds a checkpoint can be evaluated as (the registry's kinds built from a checkpoint file)."""


def load_controller(checkpoint: str, controller: str = "r1") -> Any:
    """The ``controller`` (:data:`CONTROLLERS`) from ``checkpoint``; ValueError if it is not one of those
    kinds, the checkpoint's own error if the file is not that kind's model."""
    from fly_g1_policy.controllers import make_controller

    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller '{controller}' (valid: {', '.join(CONTROLLERS)})")
    return make_controller(controller, checkpoint)


def checkpoint_error(checkpoint: str, controller: str = "r1") -> str | None:
    """Why ``checkpoint`` cannot be evaluated as ``controller`` (missing file, or the loader's own error:
    R1ModelError, CheckpointError, ...), or None; checked once in the parent, not in every worker."""
    if not Path(checkpoint).is_file():
        return f"checkpoint not found: {checkpoint}"
    try:
        load_controller(checkpoint, controller)
    except Exception as exc:  # whatever the kind's loader raises for a file that is not its model
        return str(exc)
    return None


def add_controller_argument(p: argparse.ArgumentParser) -> None:
    """``--controller {r1,t_graph}`` (default r1): what the checkpoint(s) given are."""
    p.add_argument("--controller", choices=CONTROLLERS, default="r1",
                   help="what the checkpoint is: r1 (default) or t_graph (a student)")  # fmt: skip


def init_worker(checkpoint: str, physics: str, controller: str = "r1") -> None:
    """Pool initializer: this process's controller (:data:`CONTROLLERS`) and physics (``contract`` or
    ``train``)."""
    from fly_g1_policy.rl.env import training_params
    from fly_g1_policy.schemas import RLConfig
    from fly_g1_sim.robot import robot_params
    from fly_g1_sim.typed_config import load

    _WORKER["controller"] = load_controller(checkpoint, controller)
    _WORKER["params"] = training_params(load("rl", RLConfig)) if physics == "train" else robot_params()
    _WORKER["sim"] = None


def run_condition(cond: Condition) -> dict[str, Any]:
    """One headless episode of ``cond`` in a worker set up by :func:`init_worker`: a JSON row."""
    from fly_g1_sim.runner import Simulator, run_episode
    from fly_g1_sim.terrain import make_terrain

    name, seed, speed, yaw = cond
    terrain = make_terrain(name, seed)
    if _WORKER["sim"] is None:
        _WORKER["sim"] = Simulator(terrain, _WORKER["params"])
    rec = run_episode(_WORKER["controller"], terrain, speed, yaw, simulator=_WORKER["sim"])
    return {"terrain": name, "seed": terrain.seed, "unseen": seed is not None, "speed": speed,
            "yaw_offset": yaw, **dataclasses.asdict(rec.metrics)}  # fmt: skip


def run_conditions(
    checkpoint: str,
    controller: str,
    physics: str,
    conds: list[Condition],
    workers: int,
    desc: str,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """One JSON row per condition of ``conds`` (in order), run by ``workers`` spawned processes."""
    import multiprocessing as mp

    from tqdm import tqdm

    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=init_worker, initargs=(checkpoint, physics, controller)) as pool:
        rows = pool.imap(run_condition, conds)
        return list(tqdm(rows, total=len(conds), desc=desc, unit="ep", disable=not progress))


def conditions(unseen: int, first_unseen_seed: int) -> list[Condition]:
    """(terrain, seed or None = evaluation instance, speed, yaw) of every planned episode."""
    from fly_g1_policy.rl.env import RANDOM_KINDS
    from fly_g1_sim.episode import load_protocol
    from fly_g1_sim.terrain import make_terrain, terrain_names

    proto = load_protocol()
    out: list[Condition] = []
    for name in terrain_names():
        seeds: list[int | None] = [None]
        if make_terrain(name).kind in RANDOM_KINDS:
            seeds += [first_unseen_seed + k for k in range(unseen)]
        out += [(name, s, v, y) for s in seeds for v in proto.speeds for y in proto.yaw_offsets]
    return out


def summarize(rows: list[dict[str, Any]]) -> str:
    """Successes per terrain on the evaluation instances (and on unseen seeds where there are any)."""
    evals: dict[str, list[bool]] = defaultdict(list)
    unseen: dict[str, list[bool]] = defaultdict(list)
    for r in rows:
        (unseen if r["unseen"] else evals)[r["terrain"]].append(bool(r["success"]))
    lines = [f"{'terrain':<16}{'evaluation':>12}{'unseen seeds':>14}"]
    for name, ok in evals.items():
        u = unseen.get(name)
        lines.append(f"{name:<16}{f'{sum(ok)}/{len(ok)}':>12}{(f'{sum(u)}/{len(u)}' if u else '-'):>14}")
    total = [v for ok in evals.values() for v in ok]
    total_u = [v for ok in unseen.values() for v in ok]
    lines.append(f"{'all':<16}{f'{sum(total)}/{len(total)}':>12}{f'{sum(total_u)}/{len(total_u)}':>14}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m fly_g1_policy.rl.evaluate", description=__doc__.split("\n\n")[0]
    )
    p.add_argument("--checkpoint", default="models/r1.onnx", help="ONNX checkpoint (default: models/r1.onnx)")
    add_controller_argument(p)
    p.add_argument("--unseen", type=int, default=UNSEEN,
                   help=f"unseen seeds per random terrain (default: {UNSEEN})")  # fmt: skip
    first_help = f"first unseen seed (default {FIRST_UNSEEN_SEED}; training draws rl.yaml terrain_seeds)"
    p.add_argument("--first-unseen-seed", type=int, default=FIRST_UNSEEN_SEED, help=first_help)
    p.add_argument("--physics", choices=("contract", "train"), default="contract",
                   help="contract: 1 ms x 20 (the study, default); train: rl.yaml's timestep")  # fmt: skip
    p.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    p.add_argument("--out", help="JSON rows (default: <checkpoint stem>.eval_<physics>.json beside it)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    ckpt = Path(args.checkpoint)
    error = checkpoint_error(str(ckpt), args.controller)
    if error:
        print(f"evaluate: error: {error}", file=sys.stderr)
        return 2
    conds = conditions(args.unseen, args.first_unseen_seed)
    desc = f"{args.controller} eval ({args.physics})"
    progress = not args.no_progress
    rows = run_conditions(str(ckpt), args.controller, args.physics, conds, args.workers, desc, progress)
    out = Path(args.out) if args.out else ckpt.with_name(f"{ckpt.stem}.eval_{args.physics}.json")
    out.write_text(
        json.dumps(
            {"checkpoint": str(ckpt), "controller": args.controller, "physics": args.physics, "rows": rows},
            indent=1,
        )
        + "\n"
    )
    print(summarize(rows))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
