"""`ros2` for machines without ros2cli: the verbs fly_g1 users need, with ros2cli's syntax.

    ros2 run <package> <executable> [args] [--ros-args ...]
    ros2 launch <package> <launch file> [name:=value ...]
    ros2 topic list [-t] | echo <topic> [type] [--once] [--times N] | hz <topic> [--window N]
    ros2 service list [-t] | call <service> <type> ['<yaml>']
    ros2 node list
    ros2 param list [node] | get <node> <name> | set <node> <name> <value> | dump <node>
    ros2 bag record | play | info

Anything else prints a message pointing at the real ros2cli. Errors are one line on stderr, exit code 1
(2 for bad command-line syntax), never a traceback.
"""

from __future__ import annotations

import argparse
import sys

from fly_g1_sim.signals import TERMINATED_STATUS, Terminated, restore_sigint

REAL_ROS2 = (
    "this is fly_g1's minimal ros2 command (PyPI has no ros2cli); for '{verb}' install the real ros2cli "
    "(ROS 2 Jazzy from apt: ros-jazzy-ros2cli) and source /opt/ros/jazzy/setup.bash before env.sh"
)
VERBS = ("run", "launch", "topic", "service", "node", "param", "bag")


class CliError(Exception):
    """A user error: printed as one line, exit status 1."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as argparse but without the usage dump
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    from fly_g1_sim.cli.verbs import bag, launch, node, param, run, service, topic

    parser = _Parser(
        prog="ros2",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="verbs: " + ", ".join(VERBS),
    )
    sub = parser.add_subparsers(dest="verb", metavar="verb", parser_class=_Parser)
    for module in (run, launch, topic, service, node, param, bag):
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    restore_sigint()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-") and argv[0] not in VERBS:
        sys.stderr.write(f"ros2: error: unknown verb '{argv[0]}': {REAL_ROS2.format(verb=argv[0])}\n")
        return 1
    parser = build_parser()
    if not argv:
        parser.print_help()
        return 0
    # `ros2 run pkg exe ...` passes everything after the executable through untouched.
    if argv[0] == "run":
        from fly_g1_sim.cli.verbs import run

        return _guard(lambda: run.main(argv[1:]))
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.parse_args([argv[0], "--help"])
        return 0
    return _guard(lambda: args.func(args))


def _guard(fn) -> int:
    from fly_g1_sim.rosmsg import InterfaceError

    try:
        return int(fn() or 0)
    except (CliError, InterfaceError, LookupError) as exc:
        msg = exc.args[0] if exc.args else str(exc)
        sys.stderr.write(f"ros2: error: {msg}\n")
        return 1
    except KeyboardInterrupt:
        return 130
    except Terminated:  # SIGTERM while a verb's node spins: stopped quietly, as by Ctrl-C
        return TERMINATED_STATUS


if __name__ == "__main__":
    sys.exit(main())
