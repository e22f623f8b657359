"""SIGTERM and SIGHUP stop a run like Ctrl-C (fricoll.base.stop_signals); no OpenFOAM."""

from __future__ import annotations

import os
import signal
import time

import pytest

from fricoll.base import stop_signals
from fricoll.base.errors import Interrupted


def test_while_running_turns_sigterm_into_interrupted_and_restores_the_default() -> None:
    old = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        with pytest.raises(Interrupted) as caught, stop_signals.while_running():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5.0)  # the handler raises at once; the default would end pytest
        assert caught.value.signum == signal.SIGTERM
        assert isinstance(caught.value, KeyboardInterrupt)  # every Ctrl-C cleanup runs
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGTERM, old)


def test_while_running_leaves_a_callers_own_handler_alone() -> None:
    seen: list[int] = []
    old = signal.signal(signal.SIGHUP, lambda signum, frame: seen.append(signum))
    try:
        with stop_signals.while_running():
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.2)
        assert seen == [signal.SIGHUP]
    finally:
        signal.signal(signal.SIGHUP, old)
