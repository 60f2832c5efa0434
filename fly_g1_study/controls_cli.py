"""``fly-g1 controls``: the resource-matched controls (docs/controls.md).

Trains every arm x seed of config/controls.yaml with the same distillation config, ranks each run's
snapshots on the validation suite, evaluates the pick under the study's protocol (63 conditions, motor-state
reset, probes) and on unseen seeds, then writes the controls table and learning curves. Every stage of a unit
is skipped when its output exists, so the same command resumes an interrupted run. --report-only rebuilds the
table and figure from the committed summaries (models/controls/*.summary.json) without training.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default="controls", help="config name in config/ (default: controls)")
    p.add_argument(
        "--arms", default="", help="comma-separated arms to run (default: every arm of the config)"
    )
    p.add_argument("--seeds", default="", help="comma-separated seeds to run (default: the config's)")
    p.add_argument("--stages", default="train,validate,evaluate,summarise",
                   help="comma-separated stages per unit (default: all, in order)")  # fmt: skip
    p.add_argument("--report-only", action="store_true", help="run nothing: rebuild the table and figure")
    p.add_argument("--out", help="report folder (default: <config output>/report)")
    p.add_argument("--no-progress", action="store_true")


def _pick(text: str, known: list, what: str, cast: type) -> list:
    if not text:
        return list(known)
    chosen = [cast(x) for x in text.split(",") if x.strip()]
    unknown = [x for x in chosen if x not in known]
    if unknown:
        raise ValueError(f"unknown {what} {unknown} (known: {known})")
    return chosen


def run(args: argparse.Namespace) -> int:
    from fly_g1_sim.signals import interrupt_on_signals
    from fly_g1_sim.typed_config import load
    from fly_g1_study.controls import STAGES, ControlsError, run_unit
    from fly_g1_study.controls_plan import plan_units, resolve
    from fly_g1_study.controls_report import write_report
    from fly_g1_study.schemas import ControlsConfig

    cfg = load(args.config, ControlsConfig)
    arms = _pick(args.arms, [a.name for a in cfg.arms], "arms", str)
    seeds = _pick(args.seeds, list(cfg.seeds), "seeds", int)
    stages = tuple(_pick(args.stages, list(STAGES), "stages", str))
    units = [u for u in plan_units(cfg) if u.arm.name in arms and u.seed in seeds]
    if not args.report_only:
        interrupt_on_signals()
        for i, unit in enumerate(units, 1):
            print(f"[{i}/{len(units)}] {unit.unit_id}: {', '.join(stages)}", flush=True)
            try:
                run_unit(cfg, unit, stages, progress=not args.no_progress)
            except KeyboardInterrupt:
                print(f"stopped in {unit.unit_id}; the same command resumes", file=sys.stderr)
                return 130
            except ControlsError as exc:
                print(f"fly-g1 controls: error: {exc}", file=sys.stderr)
                return 1
    out = Path(args.out) if args.out else resolve(cfg.output) / "report"
    try:
        res = write_report(resolve(cfg.models_dir), out, [a.name for a in cfg.arms], cfg.confidence,
                           cfg.bootstrap)  # fmt: skip
    except FileNotFoundError as exc:
        print(f"fly-g1 controls: {exc}", file=sys.stderr)
        return 0 if not args.report_only else 2
    print(res["md"].read_text())
    print(f"wrote {res['csv']}, {res['md']}, {res['html']} and {res['figure']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="fly-g1 controls", description=__doc__.split("\n\n")[1])
    add_arguments(p)
    try:
        return run(p.parse_args(argv))
    except ValueError as exc:
        print(f"fly-g1 controls: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
