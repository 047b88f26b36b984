"""Signals that stop a command: Ctrl-C (SIGINT) and SIGTERM both end it through the same cleanup
(temporary files and folders removed, worker processes terminated), then in one line.

`sigterm_raises` turns SIGTERM into `Terminated` (a KeyboardInterrupt, so every handler of Ctrl-C
cleans up for it too); `sigint_blocked` starts child processes that ignore SIGINT, which a terminal
sends to the whole process group: only the parent stops, and terminates them.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: the command stops as on Ctrl-C (every cleanup runs), then exits 143."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated()


@contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within: SIGTERM raises `Terminated` in the main thread (elsewhere: nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def sigint_blocked() -> Iterator[None]:
    """Within: processes started here ignore SIGINT for good (an ignored signal stays ignored across
    exec), so they never raise KeyboardInterrupt, nor print its traceback while they import. Keep it
    short (starting processes): here SIGINT is blocked, and on Linux a blocked signal stays pending
    even while ignored and arrives when the block ends, unless the kernel hands it to another thread of
    this process, which ignores it (then a second Ctrl-C stops the command)."""
    previous_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_SETMASK, previous_mask)
