"""uvicorn's HTTP protocol with a deadline for every request head (slowloris).

uvicorn arms no timer until a first response is complete: a connection that sends nothing, or
sends a request head slowly (one byte per second keeps it alive), is held for ever, and enough
of them exhaust the server's file descriptors. :class:`HeadTimeoutProtocol` gives every request
head — from the connection's first byte, or from the end of the previous response — a fixed
time to arrive in full (``DRIVETUNE_HEADER_TIMEOUT_SECONDS``), however slowly its bytes come, and
closes the connection when it does not (there is no request to answer yet, as nginx's
``client_header_timeout`` does). The body has its own deadline in the app
(:mod:`drivetune.service.api.limits`); a slow response is not limited here.
"""

from __future__ import annotations

import asyncio
import functools
import logging
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

log = logging.getLogger(__name__)


class HeadTimeoutProtocol(HttpToolsProtocol):
    """``HttpToolsProtocol`` that closes a connection whose request head is late.

    Parameters
    ----------
    head_timeout
        Seconds a request head may take to arrive in full.
    *args, **kwargs
        uvicorn's own protocol arguments.
    """

    def __init__(self, *args: Any, head_timeout: float, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._head_timeout = head_timeout
        self._head_deadline: asyncio.TimerHandle | None = None

    def _arm_head_deadline(self) -> None:
        self._cancel_head_deadline()
        self._head_deadline = self.loop.call_later(self._head_timeout, self._head_too_late)

    def _cancel_head_deadline(self) -> None:
        if self._head_deadline is not None:
            self._head_deadline.cancel()
            self._head_deadline = None

    def _head_too_late(self) -> None:
        self._head_deadline = None
        if not self.transport.is_closing():
            log.info(
                "closed a connection from %s: no complete request head within %g s",
                f"{self.client[0]}:{self.client[1]}" if self.client else "an unknown client",
                self._head_timeout,
            )
            self.transport.close()

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_head_deadline()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_head_deadline()
        super().connection_lost(exc)

    def on_headers_complete(self) -> None:
        self._cancel_head_deadline()
        super().on_headers_complete()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        # Kept alive with no pipelined request (whose head is in already, and which may now
        # take long to answer): the next head's time starts now.
        if not self.transport.is_closing() and not self.pipeline:
            self._arm_head_deadline()


def head_timeout_protocol(head_timeout: float) -> Any:
    """The protocol factory for ``uvicorn.Config(http=...)`` (picklable, for API children)."""
    return functools.partial(HeadTimeoutProtocol, head_timeout=head_timeout)
