"""Request body limits (pure ASGI middleware): 413 before a large body is read, 408 for a body
that does not arrive in time."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import anyio
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from drivetune.service.api.schemas.common import PROBLEM_MEDIA_TYPE, status_title


class BodySizeLimit:
    """Refuse request bodies larger than ``max_bytes`` with a 413 problem, and bodies that are
    not complete ``read_timeout`` seconds after the app first asks for them with a 408 problem
    that closes the connection (a client that sends headers and never the body does not hold
    its connection and a route's thread forever).

    A declared ``Content-Length`` above the limit is refused before the app runs; a chunked body
    is counted as it arrives and refused once it crosses the limit.
    """

    def __init__(self, app: ASGIApp, max_bytes: int, read_timeout: float = 30.0) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.read_timeout = read_timeout

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = _content_length(scope)
        if declared is not None and declared > self.max_bytes:
            await send_problem(scope, send, 413, _detail(self.max_bytes))
            return
        received = 0
        complete = False
        deadline: float | None = None

        async def counting_receive() -> Message:
            nonlocal received, complete, deadline
            if complete:  # e.g. a route waiting for the client to disconnect: no limit
                return await receive()
            if deadline is None:
                deadline = anyio.current_time() + self.read_timeout
            with anyio.move_on_after(max(0.0, deadline - anyio.current_time())) as scope:
                message = await receive()
            if scope.cancelled_caught:
                raise HTTPException(
                    408,
                    f"request body not received within {self.read_timeout:g} s",
                    headers={"Connection": "close"},
                )
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise HTTPException(413, _detail(self.max_bytes))
                complete = not message.get("more_body", False)
            return message

        await self.app(scope, counting_receive, send)


def _content_length(scope: Scope) -> int | None:
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


def _detail(max_bytes: int) -> str:
    return f"request body larger than {max_bytes} bytes"


async def send_problem(
    scope: Scope,
    send: Send,
    status: int,
    detail: str,
    headers: Mapping[str, str] | None = None,
    *,
    kind: str | None = None,
    close: bool = True,
) -> None:
    """Answer a problem+json from ASGI middleware (outside FastAPI's exception handlers) and,
    with ``close``, close the connection (needed when the request's body may be unread)."""
    body: dict[str, Any] = {
        "type": f"urn:drivetune:problem:{kind}" if kind else "about:blank",
        "title": status_title(status),
        "status": status,
        "detail": detail,
        "instance": scope.get("path"),
    }
    payload = json.dumps(body).encode()
    extra = [
        (name.lower().encode("latin-1"), value.encode("latin-1"))
        for name, value in (headers or {}).items()
    ]
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
                (b"content-length", str(len(payload)).encode()),
                *[(name, value) for name, value in extra if name != b"connection"],
                *([(b"connection", b"close")] if close else []),
            ],
        }
    )
    await send({"type": "http.response.body", "body": payload})
