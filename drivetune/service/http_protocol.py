"""uvicorn's HTTP protocol with a deadline and a size limit for every request head.

uvicorn arms no timer until a first response is complete: a connection that sends nothing, or
sends a request head slowly (one byte per second keeps it alive), is held for ever, and enough
of them exhaust the server's file descriptors. :class:`HeadLimitProtocol` gives every request
head — from the connection's first byte, or from the end of the previous response — a fixed
time to arrive in full (``DRIVETUNE_HEADER_TIMEOUT_SECONDS``), however slowly its bytes come, and
closes the connection when it does not (there is no request to answer yet, as nginx's
``client_header_timeout`` does). The body has its own deadline in the app
(:mod:`drivetune.service.api.limits`); a slow response is not limited here.

The parser (llhttp) buffers a request head of any size and any number of header lines, and
uvicorn hands every one of them to the app: one 1 MB header, or 20,000 headers, was answered
200. A head larger than ``DRIVETUNE_MAX_HEAD_BYTES`` or with more than
``DRIVETUNE_MAX_HEADERS`` header lines is answered ``431 Request Header Fields Too Large``
(problem+json) and the connection closed, as soon as the bytes received show it, before the
parser sees them (the head is counted up to its blank line; in a pipelined batch, a second
head arriving in the same read as the first's end is not counted).

Each open connection holds a file descriptor; when the process ran out of them, accept()
failed in a loop and every other request failed with no log line. At most
``max_connections`` are kept open (by default the descriptor limit less a reserve for the
database, the workers' pipes and files): one more is answered ``503`` with ``Retry-After`` and
closed, and the first such refusal of an episode is logged.
"""

from __future__ import annotations

import asyncio
import functools
import json
import logging
import resource
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

log = logging.getLogger(__name__)


_HEAD_END = b"\r\n\r\n"
FD_RESERVE = 128
"""File descriptors kept back from connections: database connections, worker pipes, files."""
LINGER_SECONDS = 2.0
"""How long a connection refused with 431 keeps discarding what the client still sends."""


_refusing_connections = [False]
"""Whether this process is refusing connections now (logged once per episode)."""


def connection_limit(configured: int | None) -> int:
    """``configured``, else the process's file-descriptor limit less :data:`FD_RESERVE`."""
    if configured is not None:
        return configured
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    return max(16, soft - FD_RESERVE)


class HeadLimitProtocol(HttpToolsProtocol):
    """``HttpToolsProtocol`` that closes a connection whose request head is late, and answers
    431 to one that is too large.

    Parameters
    ----------
    head_timeout
        Seconds a request head may take to arrive in full.
    max_head_bytes
        Largest request head (request line and header lines), in bytes.
    max_headers
        Most header lines in one request head.
    *args, **kwargs
        uvicorn's own protocol arguments.
    """

    def __init__(
        self,
        *args: Any,
        head_timeout: float,
        max_head_bytes: int = 65_536,
        max_headers: int = 100,
        max_connections: int | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self._max_connections = max_connections
        self._head_timeout = head_timeout
        self._head_deadline: asyncio.TimerHandle | None = None
        self._max_head_bytes = max_head_bytes
        self._max_headers = max_headers
        self._reading_head = True
        self._head_bytes = 0
        self._head_lines = 0
        self._head_tail = b""
        self._discarding = False

    def _head_too_large(self, data: bytes) -> str | None:
        """Count ``data`` into the current head; say why the head is refused, if it is."""
        window = self._head_tail + data
        end = window.find(_HEAD_END)
        head = window if end < 0 else window[: end + 2]
        carried = len(self._head_tail)
        self._head_bytes += len(head) - carried
        self._head_lines += head.count(b"\n") - self._head_tail.count(b"\n")
        self._head_tail = window[-3:] if end < 0 else b""
        if self._head_bytes > self._max_head_bytes:
            return f"request head larger than {self._max_head_bytes} bytes"
        if self._head_lines > self._max_headers + 1:  # the request line, then the headers
            return f"more than {self._max_headers} header lines"
        return None

    def _refuse_head(self, detail: str) -> None:
        log.info(
            "refused a request head from %s with 431: %s",
            f"{self.client[0]}:{self.client[1]}" if self.client else "an unknown client",
            detail,
        )
        self._answer_and_close(431, "Request Header Fields Too Large", detail)

    def _answer_and_close(
        self, status: int, title: str, detail: str, extra_headers: bytes = b""
    ) -> None:
        """Answer a problem without the app and close the connection, lingering."""
        body = json.dumps(
            {"type": "about:blank", "title": title, "status": status, "detail": detail}
        ).encode()
        self._cancel_head_deadline()
        self.transport.write(
            b"HTTP/1.1 %d %s\r\n" % (status, title.encode())
            + b"content-type: application/problem+json\r\n"
            + b"content-length: %d\r\n" % len(body)
            + extra_headers
            + b"connection: close\r\n\r\n"
            + body
        )
        # A lingering close: closing with the rest of the head unread would reset the
        # connection and lose the answer, so send it, end our side, and discard what still
        # comes until the client closes (or for LINGER_SECONDS).
        self._discarding = True
        if self.transport.can_write_eof():
            self.transport.write_eof()
        self.loop.call_later(LINGER_SECONDS, self.transport.close)

    def data_received(self, data: bytes) -> None:
        if self._discarding:
            return
        if self._reading_head:
            refusal = self._head_too_large(data)
            if refusal is not None:
                self._reading_head = False
                self._refuse_head(refusal)
                return
        super().data_received(data)

    def on_message_complete(self) -> None:
        super().on_message_complete()
        self._reading_head = True
        self._head_bytes = self._head_lines = 0
        self._head_tail = b""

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
        limit = self._max_connections
        if limit is not None and len(self.connections) > limit:
            self._refuse_connection()
        elif limit is not None and _refusing_connections[0]:
            _refusing_connections[0] = False
            log.info("open connections below the limit again (%d)", len(self.connections))

    def _refuse_connection(self) -> None:
        if not _refusing_connections[0]:  # one line per episode
            log.warning(
                "refusing connections with 503: %d open, the limit is %d "
                "(DRIVETUNE_MAX_CONNECTIONS, or the file-descriptor limit)",
                len(self.connections) - 1,
                self._max_connections,
            )
            _refusing_connections[0] = True
        self._reading_head = False
        self._answer_and_close(
            503,
            "Service Unavailable",
            f"too many open connections ({self._max_connections}); retry shortly",
            b"retry-after: 1\r\n",
        )

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_head_deadline()
        super().connection_lost(exc)

    def on_headers_complete(self) -> None:
        self._cancel_head_deadline()
        self._reading_head = False
        super().on_headers_complete()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        # Kept alive with no pipelined request (whose head is in already, and which may now
        # take long to answer): the next head's time starts now.
        if not self.transport.is_closing() and not self.pipeline:
            self._arm_head_deadline()


def head_limit_protocol(
    head_timeout: float, max_head_bytes: int, max_headers: int, max_connections: int
) -> Any:
    """The protocol factory for ``uvicorn.Config(http=...)`` (picklable, for API children)."""
    return functools.partial(
        HeadLimitProtocol,
        head_timeout=head_timeout,
        max_head_bytes=max_head_bytes,
        max_headers=max_headers,
        max_connections=max_connections,
    )
