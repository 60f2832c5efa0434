"""Signal handling of the commands: long commands (study, training) stop the way Ctrl-C stops them on
SIGINT and SIGTERM alike; ``ros2`` and the node executables take SIGINT even when started ignoring it."""

from __future__ import annotations

import signal


def interrupt_on_signals() -> None:
    """SIGINT (also when a script's background job started it ignored) and SIGTERM raise
    KeyboardInterrupt in the main thread, so ``finally`` blocks stop child processes and save state."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)


def restore_sigint() -> None:
    """Take SIGINT (Ctrl-C, ``kill -INT``) even when started as a background job of a script, where the
    shell starts it ignored (Python then keeps ignoring it, and so would every child we start)."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
