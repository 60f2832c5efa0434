"""``python -m fly_g1_policy.rl``: train the privileged reference R1 by PPO (no ROS needed)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fly_g1_policy.run_arguments import add_run_arguments
from fly_g1_sim.executor_args import add_executor_arguments, check_executor_arguments


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m fly_g1_policy.rl",
        description=(
            "Train R1 (the pretrained walker plus 187 terrain-height inputs) by PPO on the terrain "
            "curriculum: rollouts in worker processes at the training timestep (config/rl.yaml), resumable "
            "state in --out, log.csv and curves.png, ONNX export."
        ),
    )
    add_run_arguments(
        p, "rl", "runs/r1", "write the actor (+ provenance, log) here at the end",
        "export the best actor (highest curriculum score at a save; default) or the last one",
    )  # fmt: skip
    p.add_argument(
        "--init-from",
        metavar="ONNX",
        help="continue from an exported R1 (e.g. models/r1.onnx) when --out holds no state",
    )
    p.add_argument(
        "--physics",
        choices=("train", "contract"),
        default="train",
        help="rollout physics: train = config/rl.yaml's timestep (default); contract = the evaluation's "
        "1 ms x 20, to fine-tune an --init-from checkpoint where it is judged (slower per sample)",
    )
    add_executor_arguments(p, "rollout workers: ", "Ray actors")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_executor_arguments(parser, args)
    from fly_g1_sim.signals import interrupt_on_signals

    interrupt_on_signals()
    from fly_g1_policy.rl.run import RLError, RLTrainer
    from fly_g1_sim.config import ConfigError

    try:
        trainer = RLTrainer(
            args.config,
            Path(args.out),
            fresh=args.fresh,
            iterations=args.iterations,
            init_from=Path(args.init_from) if args.init_from else None,
            physics=args.physics,
        )
    except (ConfigError, RLError) as exc:
        print(f"python -m fly_g1_policy.rl: error: {exc}", file=sys.stderr)
        return 2
    if trainer.resumed:
        print(f"resuming {args.out} at iteration {trainer.iteration}")
    if not args.export_only:
        try:
            trainer.train(progress=not args.no_progress, executor=args.executor, address=args.address)
        except KeyboardInterrupt:
            print(
                f"stopped at iteration {trainer.iteration}; state saved in {args.out} (run again to resume)"
            )
            if not args.export:
                return 130
    if args.export:
        print(f"wrote {trainer.export(Path(args.export), args.which)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
