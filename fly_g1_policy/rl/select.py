"""Pick an R1 or student checkpoint on a validation suite: ``python -m fly_g1_policy.rl.select A.onnx ...``.

The trainer's own pick (highest curriculum score) predicts the study poorly (run 13's best by score
evaluated 29/63 where an earlier actor of the same run had 34, docs/r1.md). Choosing among candidates by the
study's own 63 conditions would select on the test set, so this runs every candidate on the validation
conditions of ``config/validation.yaml`` (the study's terrains and speeds at other yaw offsets, random
terrains at other seeds) with the contract's 1 ms x 20 physics and ranks them by successes, ties broken by
the mean progress ratio min(1, dx / required dx). Prints a table and writes JSON rows. The same suite
picks among student snapshots (``--controller t_graph``; the distillation's own ``best.onnx`` is chosen by
its few training-evaluation conditions). ``--export-pick`` copies the pick with its provenance.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from fly_g1_policy.rl.evaluate import FIRST_UNSEEN_SEED, UNSEEN, Condition, add_controller_argument
from fly_g1_policy.schemas import ValidationConfig
from fly_g1_sim.config import ConfigError
from fly_g1_sim.typed_config import load


def validation_conditions(cfg: ValidationConfig, config_name: str = "validation") -> list[Condition]:
    """(terrain, seed or None = fixed geometry, speed, yaw) of every validation episode of ``cfg`` (the
    suite of ``config/<config_name>.yaml``, named in errors; ``terrains``, if given, narrows the suite to
    those terrains).

    Raises :class:`ConfigError` if a yaw offset is one of the protocol's or a seed is an evaluation,
    training or default unseen seed."""
    from fly_g1_policy.rl.env import RANDOM_KINDS
    from fly_g1_sim.episode import load_protocol
    from fly_g1_sim.terrain import make_terrain, terrain_names

    yaws = [float(y) for y in cfg.yaw_offsets]
    seeds = [int(s) for s in cfg.seeds]
    if not yaws or not seeds:
        raise ConfigError(f"{config_name}.yaml: yaw_offsets and seeds must be non-empty")
    proto = load_protocol()
    clash = sorted(set(yaws) & set(proto.yaw_offsets))
    if clash:
        raise ConfigError(f"{config_name}.yaml: yaw offsets {clash} are the evaluation's")
    lo, hi = load("rl").episode.terrain_seeds
    names = list(cfg.terrains or terrain_names())
    unknown = sorted(set(names) - set(terrain_names()))
    if unknown:
        raise ConfigError(f"{config_name}.yaml: unknown terrains {unknown} (known: {list(terrain_names())})")
    instances = {n: make_terrain(n) for n in names}
    unseen = range(FIRST_UNSEEN_SEED, FIRST_UNSEEN_SEED + UNSEEN)
    forbidden = {t.seed for t in instances.values()} | set(unseen)
    bad = sorted(s for s in seeds if s in forbidden or lo <= s <= hi)
    if bad:
        raise ConfigError(f"{config_name}.yaml: seeds {bad} are evaluation, training or unseen seeds")
    out: list[Condition] = []
    for name, terrain in instances.items():
        random = terrain.kind in RANDOM_KINDS
        for v in proto.speeds:
            out += [(name, seeds[k % len(seeds)] if random else None, v, y) for k, y in enumerate(yaws)]
    return out


def rank(results: dict[str, list[dict[str, Any]]]) -> list[tuple[str, int, float]]:
    """(checkpoint, successes, mean progress ratio), best first."""
    scored = []
    for ckpt, rows in results.items():
        ok = sum(bool(r["success"]) for r in rows)
        prog = [min(1.0, r["forward_displacement"] / r["required_displacement"]) for r in rows]
        scored.append((ckpt, ok, sum(prog) / max(1, len(prog))))
    return sorted(scored, key=lambda s: (-s[1], -s[2]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m fly_g1_policy.rl.select", description=__doc__.split("\n\n")[0]
    )
    p.add_argument("checkpoints", nargs="+", help="ONNX checkpoints to compare (all of one --controller)")
    add_controller_argument(p)
    p.add_argument("--config", default="validation", help="config in config/ (default: validation)")
    p.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    p.add_argument("--out", default="select.json", help="JSON rows per checkpoint (default: select.json)")
    p.add_argument("--export-pick", metavar="ONNX",
                   help="copy the picked checkpoint (+ its provenance JSON) here")  # fmt: skip
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    missing = [c for c in args.checkpoints if not Path(c).is_file()]
    if missing:
        print(f"select: error: checkpoint not found: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        conds = validation_conditions(load(args.config), args.config)
    except ConfigError as exc:
        print(f"select: error: {exc}", file=sys.stderr)
        return 2
    from fly_g1_policy.rl.evaluate import checkpoint_error, run_conditions

    for ckpt in args.checkpoints:  # a wrong kind fails here, before any run
        error = checkpoint_error(ckpt, args.controller)
        if error:
            print(f"select: error: {error}", file=sys.stderr)
            return 2
    results: dict[str, list[dict[str, Any]]] = {}
    for ckpt in args.checkpoints:
        desc = f"validate {Path(ckpt).name}"
        results[ckpt] = run_conditions(ckpt, args.controller, "contract", conds, args.workers, desc,
                                       not args.no_progress)  # fmt: skip
    ranked = rank(results)
    width = max(len(c) for c in args.checkpoints)
    print(f"{'checkpoint':<{width}}  successes  mean progress")
    for ckpt, ok, prog in ranked:
        print(f"{ckpt:<{width}}  {f'{ok}/{len(conds)}':>9}  {prog:13.3f}")
    print(f"pick: {ranked[0][0]}")
    blob = {"config": args.config, "controller": args.controller, "results": results}
    Path(args.out).write_text(json.dumps(blob, indent=1) + "\n")
    print(f"wrote {args.out}")
    if args.export_pick:
        from fly_g1_policy.train.run import copy_export

        copy_export(Path(ranked[0][0]), Path(args.export_pick))
        print(f"wrote {args.export_pick}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
