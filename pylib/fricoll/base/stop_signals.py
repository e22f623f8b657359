"""SIGTERM and SIGHUP stop a run like Ctrl-C: they raise ``Interrupted`` (a KeyboardInterrupt),
so every cleanup that runs for Ctrl-C (the solver stopped, its case kept under ``failed/``)
runs for them too.

The CLI installs the handlers for its whole command (``install``). ``fricoll.run`` called
from a script or a process pool installs them for the run only, and only where the signal is
still at its default (``while_running``): without them SIGTERM would end the process at once,
leaving its attempt folder empty and its solver case to the next run's clean-up of stale work
folders. A caller's own handlers (the CLI's, the sweep engine's, a notebook's) are left alone.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any

from fricoll.base.errors import Interrupted

HANDLED_SIGNALS = (signal.SIGTERM, signal.SIGHUP)  #: handled like Ctrl-C (SIGINT)


def raise_interrupted(signum: int, frame: FrameType | None) -> None:
    """The handler: later signals, while the cleanup of the first runs, are ignored, so that
    the cleanup (keeping the case and its log) is not itself interrupted."""
    for sig in HANDLED_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    raise Interrupted(signum)


def install(only_defaults: bool = False) -> dict[int, Any]:
    """SIGTERM and SIGHUP raise Interrupted (``only_defaults``: only those still at SIG_DFL);
    returns the previous handlers to ``restore``. Outside the main thread nothing changes."""
    previous: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return previous
    for sig in HANDLED_SIGNALS:
        with contextlib.suppress(ValueError, OSError):
            if only_defaults and signal.getsignal(sig) is not signal.SIG_DFL:
                continue
            previous[sig] = signal.signal(sig, raise_interrupted)
    return previous


def restore(previous: dict[int, Any]) -> None:
    for sig, handler in previous.items():
        with contextlib.suppress(ValueError, OSError):
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


@contextlib.contextmanager
def while_running() -> Iterator[None]:
    """SIGTERM and SIGHUP raise Interrupted inside the block, where they were at SIG_DFL."""
    previous = install(only_defaults=True)
    try:
        yield
    finally:
        restore(previous)
