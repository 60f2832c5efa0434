"""``fly-g1 sweep CONFIG``: the perturbation sweep (docs/sweep.md).

Plays controllers x terrains (fixed and random seeds) x speeds x yaw offsets x perturbation levels (one
kind varied at a time, plus the unperturbed baseline) headless on the local process pool or on Ray, then
writes the table (table.csv, table.jsonl), the figures (figures/sweep_<kind>.png) and the report
(report.md, report.html) to the sweep directory. Each finished run appends its row to results.jsonl, so an
interrupted sweep resumes where it stopped (the same command again).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from fly_g1_sim.config import repo_root
from fly_g1_sim.executor_args import add_executor_arguments


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="sweep config: a name in config/ (e.g. sweep) or a YAML file path")
    p.add_argument("--out", help="sweep directory (default: the config's output, relative to the checkout)")
    p.add_argument(
        "--workers", type=int, help="local worker processes, or the CPUs of the Ray head (default: config)"
    )
    add_executor_arguments(p, "")
    p.add_argument("--only", default="", help="play only planned runs whose id contains this text")
    p.add_argument("--limit", type=int, default=0, help="play at most this many of the pending runs")
    p.add_argument("--fresh", action="store_true", help="delete the sweep directory first")
    p.add_argument("--results-only", action="store_true", help="play nothing: rebuild table, figures, report")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def sweep_dir(cfg_output: str, out: str | None) -> Path:
    """The sweep directory: ``--out`` (relative to the working directory) or the config's output
    (relative to the checkout)."""
    path = Path(out or cfg_output)
    if not path.is_absolute():
        path = Path.cwd() / path if out else repo_root() / path
    return path


def run(args: argparse.Namespace) -> int:
    from fly_g1_sim.signals import interrupt_on_signals
    from fly_g1_sim.typed_config import load
    from fly_g1_study.records import read_jsonl
    from fly_g1_study.schemas import SweepConfig
    from fly_g1_study.sweep import pending, plan_sweep, run_sweep, write_plan
    from fly_g1_study.sweep_results import write_results

    if args.executor != "ray" and args.address:
        raise ValueError("--address needs --executor ray")
    cfg = load(args.config, SweepConfig)
    out = sweep_dir(cfg.output, args.out)
    if args.fresh and out.exists():
        shutil.rmtree(out)
    runs = plan_sweep(cfg)
    write_plan(out, cfg, runs)
    start = time.perf_counter()
    if not args.results_only:
        todo = [r for r in runs if args.only in r.run_id]
        if args.only and not todo:
            raise ValueError(f"--only '{args.only}' matches no planned run")
        if args.limit > 0:
            todo = pending(todo, out)[: args.limit]
        interrupt_on_signals()
        try:
            run_sweep(
                cfg, todo, out, args.executor, args.address, args.workers, progress=not args.no_progress
            )
        except KeyboardInterrupt:
            done = len(read_jsonl(out / "results.jsonl"))
            print(f"stopped with {done} runs done in {out}; the same command resumes", file=sys.stderr)
            return 130
    wall = time.perf_counter() - start
    done = len(read_jsonl(out / "results.jsonl"))
    print(f"sweep directory: {out} ({done} of {len(runs)} planned runs done; {wall:.1f} s wall)")
    if done:
        res = write_results(out, cfg.confidence, cfg.bootstrap)
        print(f"  table: {res['csv']} and {res['jsonl']}; report: {res['md']} and {res['html']}")
        for row in res["table"]:
            print(
                f"  {row['controller']:<10} {row['kind']:<15} {row['level']:>8g} "
                f"{row['successes']:>4}/{row['runs']:<4} success {row['success_rate']:.2f} "
                f"E_v {row['ev_median']:.3f}"
            )
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="fly-g1 sweep", description=__doc__.split("\n\n")[1])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
