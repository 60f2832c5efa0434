"""The command-line options every resumable training command shares (``train``: distillation, ``rl``: PPO)."""

from __future__ import annotations

import argparse


def add_run_arguments(
    p: argparse.ArgumentParser, config: str, out: str, export_help: str, which_help: str
) -> None:
    """--config, --out, --fresh, --iterations, --export, --export-only, --which best|last, --no-progress."""
    p.add_argument(
        "--config", default=config, help=f"config name in config/ or a YAML path (default: {config})"
    )
    p.add_argument("--out", default=out, help=f"run directory: state.pt, logs, curves.png (default: {out})")
    p.add_argument("--fresh", action="store_true", help="start over even if --out holds a state")
    p.add_argument("--iterations", type=int, help="override the config's iteration count (extends a run)")
    p.add_argument("--export", metavar="ONNX", help=export_help)
    p.add_argument("--export-only", action="store_true", help="do not train; export the state in --out")
    p.add_argument("--which", choices=("best", "last"), default="best", help=which_help)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
