"""`ros2 run <package> <executable> [args] [--ros-args ...]`, resolved through the ament index."""

from __future__ import annotations

import os
import shlex

from fly_g1_sim import ament


def add_parser(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run an executable of a package",
        description="Run a package's executable (found in <prefix>/lib/<package>).",
    )
    p.add_argument("--prefix", help="prefix command, e.g. 'gdb -ex run --args'")
    p.add_argument("package")
    p.add_argument("executable")
    p.add_argument("argv", nargs="*", help="arguments passed to the executable (and --ros-args ...)")


USAGE = "usage: ros2 run [--prefix PREFIX] <package> <executable> [args ...] [--ros-args ...]"


def main(argv: list[str]) -> int:
    """Replace this process by the executable (signals and exit status pass straight through)."""
    prefix: list[str] = []
    while argv and argv[0].startswith("-"):
        if argv[0] in ("-h", "--help"):
            print(USAGE)
            return 0
        if argv[0] == "--prefix" and len(argv) > 1:
            prefix = shlex.split(argv[1])
            argv = argv[2:]
        elif argv[0].startswith("--prefix="):
            prefix = shlex.split(argv[0].split("=", 1)[1])
            argv = argv[1:]
        else:
            raise LookupError(f"unknown option '{argv[0]}' ({USAGE})")
    if len(argv) < 2:
        raise LookupError(f"package and executable required ({USAGE})")
    package, executable, rest = argv[0], argv[1], argv[2:]
    path = str(ament.executable_path(package, executable))
    cmd = [*prefix, path, *rest]
    os.execvp(cmd[0], cmd)
    return 0  # not reached
