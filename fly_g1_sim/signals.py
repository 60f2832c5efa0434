"""Signal handling of the commands: long commands (study, training) stop the way Ctrl-C stops them on
SIGINT and SIGTERM alike; ``ros2`` and the node executables take SIGINT even when started ignoring it."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

TERMINATED_STATUS = 128 + signal.SIGTERM
"""The conventional exit status of a command stopped by SIGTERM (143)."""


class Terminated(BaseException):
    """Raised in the main thread by SIGTERM inside :func:`sigterm_raises`; a BaseException, as
    KeyboardInterrupt, so ``except Exception`` blocks let it through."""


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated` in the main thread (``finally`` blocks run, the
    caller exits with :data:`TERMINATED_STATUS`); the previous handler is restored on leaving."""

    def terminated(signum, frame):
        raise Terminated

    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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
