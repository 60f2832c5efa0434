"""Long commands (study, training) stop the way Ctrl-C stops them on SIGINT and SIGTERM alike."""

from __future__ import annotations

import signal


def interrupt_on_signals() -> None:
    """SIGINT (also when a script's background job started it ignored) and SIGTERM raise
    KeyboardInterrupt in the main thread, so ``finally`` blocks stop child processes and save state."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)
