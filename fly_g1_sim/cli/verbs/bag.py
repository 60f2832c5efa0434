"""`ros2 bag record | play | info | reindex`, backed by the project's recorder and replay (fly_g1_sim.bag)."""

from __future__ import annotations

import argparse

VERBS = ("record", "play", "info", "reindex")


def add_parser(sub) -> None:
    p = sub.add_parser("bag", help="record, play and inspect rosbag2 (MCAP) bags")
    p.add_argument("bag_verb", choices=VERBS)
    p.add_argument("rest", nargs=argparse.REMAINDER, help="arguments of the sub-verb")
    p.set_defaults(func=main)


def main(args) -> int:
    from fly_g1_sim.cli.verbs import bag_commands as cli

    return int(cli.main([args.bag_verb, *args.rest]) or 0)
