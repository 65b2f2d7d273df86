"""SIGTERM and SIGINT as a request to stop: handlers installed for a while, then put back."""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable
from types import FrameType
from typing import Any

log = logging.getLogger(__name__)


SignalHandlers = dict[int, Any]


def install_signal_handlers(stop: Callable[[], None]) -> SignalHandlers:
    """Call ``stop`` on SIGTERM and SIGINT (main thread only).

    Returns
    -------
    dict
        The previous handlers, for :func:`restore_signal_handlers`.
    """

    def react(signum: int) -> None:
        log.info("received %s: finishing the current iteration", signal.Signals(signum).name)
        stop()

    def handler(signum: int, _frame: FrameType | None) -> None:
        # Not ``stop()`` here: a handler runs on the main thread between two bytecodes, possibly
        # inside ``Event.wait()`` holding the event's (non-reentrant) lock, which ``Event.set()``
        # would then wait for forever — a second Ctrl-C used to hang the worker this way.
        thread = threading.Thread(
            target=react, args=(signum,), name="drivetune-signal", daemon=True
        )
        thread.start()
        # A moment for it to land before the main thread computes on: a worker asks its stop
        # flag before every chunk of a batch (jobs/chunks.py), and without this wait it would
        # compute one more chunk first. Bounded: when the main thread holds the event's lock the
        # join times out and the flag is set once the lock is free.
        thread.join(0.1)

    return {signum: signal.signal(signum, handler) for signum in (signal.SIGTERM, signal.SIGINT)}


def restore_signal_handlers(previous: SignalHandlers) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced."""
    for signum, handler in previous.items():
        signal.signal(signum, handler)
