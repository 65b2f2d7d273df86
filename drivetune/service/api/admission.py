"""Load shedding (pure ASGI middleware): a bounded backlog of requests, answered 503 when full.

Without it, every request that arrived was computed, however late: offered more than it could
serve, the API queued without bound (48-60 s latencies at 200 req/s with the cores shared),
computing answers for clients that had long given up. Here at most ``max_active`` requests are
in the app at once; up to ``backlog`` more wait for a place, in arrival order, for at most
``wait_seconds``; a request that finds the backlog full, or waited the longest allowed, is
answered ``503`` with ``Retry-After`` at once (as is one whose expected wait — the requests
ahead of it times the smoothed time a request spends in the app, over ``max_active`` — exceeds
``wait_seconds``: it would wait in vain), and a waiting request whose client disconnects is
dropped without being computed. So every answer comes within about ``wait_seconds`` plus
one request's own time, and once a burst is over no backlog is left.

``/healthz``, ``/readyz`` and the progress streams (long-lived, capped by
:class:`~drivetune.service.api.events.ProgressHub`) are not counted.
"""

from __future__ import annotations

import asyncio
import logging
import math
import re
import time
from collections import deque

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from drivetune.service.api.limits import send_problem

log = logging.getLogger(__name__)

RETRY_AFTER_SECONDS = 1
SMOOTHING = 0.05
"""Weight of the newest request in the smoothed time of a request in the app."""
QUIET_SECONDS = 10.0
"""A refusal this long after the previous one begins a new episode (and is logged)."""
UNCOUNTED = re.compile(r"^/(healthz|readyz|api/v1/studies/[^/]+/events)$")


class Admission:
    """Admit at most ``max_active`` requests at once, queue ``backlog`` more for
    ``wait_seconds`` at most, refuse the rest with 503 + ``Retry-After``.

    Parameters
    ----------
    app
        The application.
    max_active
        Requests in the app at once.
    backlog
        Requests that may wait for a place.
    wait_seconds
        Longest wait for a place.
    """

    def __init__(self, app: ASGIApp, max_active: int, backlog: int, wait_seconds: float) -> None:
        self.app = app
        self.max_active = max_active
        self.backlog = backlog
        self.wait_seconds = wait_seconds
        self._active = 0
        self._waiting: deque[asyncio.Future[None]] = deque()
        self._last_refusal = -math.inf
        self._service_seconds = 0.01
        """Smoothed wall time of one request in the app."""
        self.shed = 0
        """Requests refused with 503 so far."""
        self.dropped = 0
        """Waiting requests dropped because their client left."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or UNCOUNTED.match(scope["path"]):
            await self.app(scope, receive, send)
            return
        if self._active < self.max_active and not self._waiting:
            self._active += 1
        else:
            receive = await self._wait_for_a_place(scope, receive, send)  # type: ignore[assignment]
            if receive is None:
                return
        admitted = time.monotonic()
        try:
            await self.app(scope, receive, send)
        finally:
            elapsed = time.monotonic() - admitted
            self._service_seconds += SMOOTHING * (elapsed - self._service_seconds)
            self._release()

    def _release(self) -> None:
        self._active -= 1
        while self._waiting and self._active < self.max_active:
            place = self._waiting.popleft()
            if not place.done():
                self._active += 1
                place.set_result(None)

    async def _wait_for_a_place(self, scope: Scope, receive: Receive, send: Send) -> Receive | None:
        """Wait for a place; return the receive channel to use, or None if answered here."""
        if len(self._waiting) >= self.backlog:
            await self._refuse(scope, send, f"the request backlog is full ({self.backlog} waiting)")
            return None
        # Little's law: places free up at max_active / (time a request spends in the app)
        expected = (len(self._waiting) + 1) * self._service_seconds / self.max_active
        if expected > self.wait_seconds:  # it would wait in vain: say so now
            await self._refuse(
                scope, send, f"the expected wait ({expected:.2g} s) exceeds {self.wait_seconds:g} s"
            )
            return None
        place: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._waiting.append(place)
        received: list[Message] = []
        watch = (  # a bodiless request: watch its connection while it waits
            asyncio.ensure_future(_until_disconnect(receive, received))
            if scope["method"] in ("GET", "HEAD")
            else None
        )
        try:
            await asyncio.wait(
                [place] if watch is None else [place, watch],
                timeout=self.wait_seconds,
                return_when=asyncio.FIRST_COMPLETED,
            )
        finally:
            if watch is not None:
                watch.cancel()
        if not place.done():
            place.cancel()  # _release skips it
            if watch is not None and watch.done() and not watch.cancelled():
                watch.exception()  # retrieved: a failed receive is a gone client too
                self.dropped += 1
                log.debug(
                    "dropped %s %s: the client left while waiting", scope["method"], scope["path"]
                )
                return None
            await self._refuse(
                scope, send, f"no place within {self.wait_seconds:g} s ({self.max_active} busy)"
            )
            return None
        return _replaying(received, receive)

    async def _refuse(self, scope: Scope, send: Send, reason: str) -> None:
        self.shed += 1
        now = time.monotonic()
        if now - self._last_refusal > QUIET_SECONDS:  # one line per episode, not per request
            log.warning(
                "shedding load: %s; answering 503 (%d refused, %d dropped in all)",
                reason,
                self.shed,
                self.dropped,
            )
        self._last_refusal = now
        await send_problem(
            scope,
            send,
            503,
            f"the server is overloaded: {reason}; retry shortly",
            {"Retry-After": str(RETRY_AFTER_SECONDS)},
            kind="overloaded",
            close=scope["method"] not in ("GET", "HEAD"),  # a body may be unread
        )


async def _until_disconnect(receive: Receive, received: list[Message]) -> None:
    while True:
        message = await receive()
        received.append(message)
        if message["type"] == "http.disconnect":
            return


def _replaying(received: list[Message], receive: Receive) -> Receive:
    """``receive`` that first returns what the watch read while the request waited."""
    if not received:
        return receive
    pending = deque(received)

    async def replay() -> Message:
        return pending.popleft() if pending else await receive()

    return replay
