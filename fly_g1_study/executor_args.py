"""The ``--executor`` and ``--address`` arguments shared by ``fly-g1 study`` and ``fly-g1 sweep``."""

from __future__ import annotations

import argparse


def add_executor_arguments(p: argparse.ArgumentParser, scope: str = "") -> None:
    """Add ``--executor {local,ray}`` and ``--address HOST:PORT``; ``scope`` prefixes the executor's help
    (e.g. "headless: " where another back end ignores it)."""
    p.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help=f"{scope}a local process pool (default) or Ray tasks (docs/ray.md)",
    )
    p.add_argument(
        "--address", default="", help="ray: HOST:PORT of a running cluster (default: start one on 127.0.0.1)"
    )
