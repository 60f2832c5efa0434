"""`ros2 bag record | play | info`, backed by the project's recorder and replay.

The implementations live in ``fly_g1_sim.bag``; until that module exists each sub-verb says so.
"""

from __future__ import annotations

import argparse
import importlib


def add_parser(sub) -> None:
    p = sub.add_parser("bag", help="record, play and inspect rosbag2 (MCAP) bags")
    p.add_argument("bag_verb", choices=("record", "play", "info"))
    p.add_argument("rest", nargs=argparse.REMAINDER, help="arguments of the sub-verb")
    p.set_defaults(func=main)


def main(args) -> int:
    try:
        module = importlib.import_module("fly_g1_sim.bag.cli")
    except ModuleNotFoundError:
        raise LookupError(
            f"'ros2 bag {args.bag_verb}' is not available in this version of fly_g1 (the recorder and "
            "replay are not built yet); use the real rosbag2 (ros-jazzy-rosbag2) on a full ROS 2 install"
        ) from None
    return int(module.main([args.bag_verb, *args.rest]) or 0)
