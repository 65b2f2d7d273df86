"""A body's background heartbeat: an action on a timer thread while the body runs."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def repeating(seconds: float, action: Callable[[], bool | None], name: str) -> Iterator[None]:
    """Call ``action`` every ``seconds`` on a daemon thread named ``name`` while the body runs;
    an action that returns ``False`` ends the beats early. The thread is joined on exit."""
    done = threading.Event()

    def beat() -> None:
        while not done.wait(seconds):
            if action() is False:
                return

    thread = threading.Thread(target=beat, name=name, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
