"""The ``--executor`` and ``--address`` arguments shared by ``fly-g1 study``, ``fly-g1 sweep``, ``fly-g1
train`` and ``python -m fly_g1_policy.rl``."""

from __future__ import annotations

import argparse

EXECUTORS = ("local", "ray")


def add_executor_arguments(p: argparse.ArgumentParser, scope: str = "", ray: str = "Ray tasks") -> None:
    """Add ``--executor {local,ray}`` and ``--address HOST:PORT``; ``scope`` prefixes the executor's help
    (e.g. "headless: " where another back end ignores it), ``ray`` names what runs on Ray."""
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help=f"{scope}a local process pool (default) or {ray} (docs/ray.md)",
    )
    p.add_argument(
        "--address", default="", help="ray: HOST:PORT of a running cluster (default: start one on 127.0.0.1)"
    )


def check_executor_arguments(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit through ``p.error`` (status 2, usage and message on stderr) where ``--address`` is given
    without ``--executor ray``."""
    if args.address and args.executor != "ray":
        p.error("--address needs --executor ray")
