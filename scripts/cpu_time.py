"""CPU time of a running process tree (a trainer and its workers): python scripts/cpu_time.py PID

Prints user + system seconds of PID and every live descendant, plus what PID's finished children spent
(their times as the kernel adds them to the parent on wait), and that total in CPU-hours."""

from __future__ import annotations

import sys

import psutil


def tree_cpu_s(pid: int) -> float:
    root = psutil.Process(pid)
    total = 0.0
    for p in [root, *root.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += t.user + t.system + t.children_user + t.children_system
    return total


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    s = tree_cpu_s(int(sys.argv[1]))
    print(f"{s:.0f} CPU-s = {s / 3600:.2f} CPU-h")
