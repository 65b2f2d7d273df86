"""Learn, inside the app, that the server has begun to shut down.

uvicorn stops on SIGINT/SIGTERM by closing its listening sockets and then waiting
(``timeout_graceful_shutdown``) for open responses to finish before it runs the lifespan's
shutdown; an event stream never finishes by itself, so every stream was cancelled after the
wait with an ERROR traceback each. :func:`on_shutdown_signal` chains a callback in front of the
signal handlers uvicorn installed (it installs them before the lifespan starts, in the main
thread), so the app can end its streams at once when the signal comes. It does nothing off
the main thread (an in-process test client), where signals cannot be handled.
"""

from __future__ import annotations

import asyncio
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

SHUTDOWN_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def on_shutdown_signal(callback: Callable[[], None]) -> Iterator[None]:
    """While in the context, run ``callback`` in the running event loop on SIGINT/SIGTERM,
    then the handler that was installed before (uvicorn's), as if it had been called alone."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    loop = asyncio.get_running_loop()
    previous = {signum: signal.getsignal(signum) for signum in SHUTDOWN_SIGNALS}

    def handler(signum: int, frame: FrameType | None) -> None:
        loop.call_soon_threadsafe(callback)
        before = previous[signal.Signals(signum)]
        if callable(before):
            before(signum, frame)
        elif before == signal.SIG_DFL:  # nobody else handles it: the default action
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)

    for signum in SHUTDOWN_SIGNALS:
        signal.signal(signum, handler)
    try:
        yield
    finally:
        for signum, before in previous.items():
            if signal.getsignal(signum) is handler:
                signal.signal(signum, before)
