"""``python -m fly_g1_policy.train``: distil the T_graph core from the reference walker (no ROS needed)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fly_g1_policy.run_arguments import add_run_arguments
from fly_g1_sim.executor_args import add_executor_arguments, check_executor_arguments


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fly-g1 train",
        description=(
            "Distil the T_graph core from the reference walker: DAgger rollouts in the headless simulator "
            "(worker processes), truncated BPTT on CPU, periodic evaluation, resumable checkpoints in --out, "
            "ONNX export of the best evaluation or the last parameters."
        ),
    )
    add_run_arguments(
        p, "train", "runs/t_graph", "also write the exported checkpoint (+ provenance) here",
        "export the best training evaluation (default; <out>/best.onnx) or the current parameters "
        "(<out>/last.onnx), e.g. to compare snapshots with python -m fly_g1_policy.rl.select",
    )  # fmt: skip
    add_executor_arguments(p, "rollouts: ")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_executor_arguments(parser, args)
    from fly_g1_sim.signals import interrupt_on_signals

    interrupt_on_signals()  # the state is saved on SIGINT/SIGTERM; the same command resumes
    from fly_g1_policy.train.run import Trainer, TrainError, copy_export
    from fly_g1_sim.config import ConfigError

    try:
        trainer = Trainer(args.config, Path(args.out), fresh=args.fresh, iterations=args.iterations)
    except (ConfigError, TrainError) as exc:
        print(f"fly-g1 train: error: {exc}", file=sys.stderr)
        return 2
    if trainer.resumed:
        print(f"resuming {args.out} at iteration {trainer.state.iteration}")
    if not args.export_only:
        trainer.train(progress=not args.no_progress, executor=args.executor, address=args.address)
    exported = trainer.export(Path(args.out) / f"{args.which}.onnx", args.which)
    print(f"wrote {exported} (iteration {trainer.exported_params(args.which)[1]})")
    if args.export:
        copy_export(exported, Path(args.export))
        print(f"wrote {args.export}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
