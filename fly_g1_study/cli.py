"""``fly-g1 study``: run the study's planned runs with one back end and write the study directory."""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from fly_g1_sim.config import repo_root
from fly_g1_sim.executor_args import add_executor_arguments
from fly_g1_study.schemas import StudyConfig


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default="study", help="config name in config/ (default: study)")
    p.add_argument("--out", help="study directory (default: study.yaml output)")
    p.add_argument("--backend", choices=("headless", "ros"), default="headless")
    p.add_argument(
        "--checkpoint", default="", help="T_graph ONNX checkpoint (default: study.yaml / models.yaml)"
    )
    p.add_argument("--workers", type=int, help="headless worker processes (default: study.yaml workers)")
    add_executor_arguments(p, "headless: ")
    p.add_argument("--only", default="", help="run only planned runs whose id contains this text")
    p.add_argument("--fresh", action="store_true", help="delete the study directory first")
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from fly_g1_sim.signals import interrupt_on_signals
    from fly_g1_sim.typed_config import load, replace
    from fly_g1_study.protocol import build_protocol, check_controllers, plan_runs, write_protocol
    from fly_g1_study.records import read_jsonl

    if args.backend == "ros" and (args.executor != "local" or args.address):
        raise ValueError("--executor / --address apply to the headless back end only")
    cfg = load(args.config)
    if args.checkpoint:
        cfg = replace(cfg, controllers={**cfg.controllers, "t_graph": args.checkpoint})
    out = Path(args.out or cfg.output)
    if not out.is_absolute():
        out = Path.cwd() / out if args.out else repo_root() / out
    if args.fresh and out.exists():
        shutil.rmtree(out)
    runs = plan_runs(cfg)
    if args.only:
        runs = [r for r in runs if args.only in r.run_id]
        if not runs:
            raise ValueError(f"--only '{args.only}' matches no planned run")
    check_controllers(cfg, runs)  # a bad checkpoint fails here, before protocol.json exists
    protocol = out / "protocol.json"
    new_protocol = not protocol.exists()
    write_protocol(out, build_protocol(cfg, plan_runs(cfg), args.backend))
    workers = int(cfg.workers if args.workers is None else args.workers)
    start = time.perf_counter()
    interrupt_on_signals()  # SIGTERM too: the ROS back end's finally blocks stop the graph processes
    try:
        _run_backend(args, runs, out, cfg, workers)
    except KeyboardInterrupt:
        done = len(read_jsonl(out / "results.jsonl"))
        print(f"stopped with {done} runs done in {out}; the same command resumes", file=sys.stderr)
        return 130
    except BaseException:
        if new_protocol and not read_jsonl(out / "results.jsonl"):
            protocol.unlink(missing_ok=True)  # nothing ran: the protocol must not block a corrected rerun
        raise
    wall = time.perf_counter() - start
    rows = {r["run_id"]: r for r in read_jsonl(out / "results.jsonl")}
    print(
        f"study directory: {out} ({len(rows)} of {len(plan_runs(cfg))} planned runs done; {wall:.1f} s wall)"
    )
    for (controller, intervention), label in {
        ("t_graph", "intact"): "t_graph intact",
        ("reference", "intact"): "reference",
        ("t_graph", "reset"): "t_graph reset",
    }.items():
        sel = [
            r for r in rows.values() if r["controller"] == controller and r["intervention"] == intervention
        ]
        if sel:
            print(f"  {label:<15} {sum(r['success'] for r in sel)}/{len(sel)} successes")
    return 0


def _run_backend(args: argparse.Namespace, runs: list, out: Path, cfg: StudyConfig, workers: int) -> None:
    """Run ``runs`` into the study directory ``out`` with the back end and executor of ``args``."""
    if args.backend == "headless" and args.executor == "ray":
        from fly_g1_study.ray_executor import run_ray

        run_ray(
            runs,
            out,
            cfg.controllers,
            float(cfg.probes.depth_value),
            address=args.address,
            num_cpus=workers,
            object_store_mb=int(cfg.ray.object_store_mb),
            max_retries=int(cfg.ray.max_retries),
            progress=not args.no_progress,
        )
    elif args.backend == "headless":
        from fly_g1_study.headless import run_headless

        run_headless(runs, out, cfg.controllers, float(cfg.probes.depth_value), workers, not args.no_progress)
    else:
        from fly_g1_study.ros_backend import run_ros

        run_ros(runs, out, cfg, progress=not args.no_progress)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="fly-g1 study", description=__doc__)
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
