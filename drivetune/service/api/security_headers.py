"""Security headers on every response (pure ASGI middleware).

* ``X-Content-Type-Options: nosniff`` — a browser never guesses a script or page out of a
  JSON or text answer.
* ``X-Frame-Options: DENY`` and CSP ``frame-ancestors 'none'`` — no page of another site can
  frame the dashboard or ``/docs`` to trick clicks (cancel) out of a user.
* ``Referrer-Policy: no-referrer`` — study links do not leak to other sites.
* ``Content-Security-Policy`` — the dashboard loads only its own scripts, styles, images and
  API (:data:`APP_POLICY`; Plotly sets inline styles, hence ``style-src 'unsafe-inline'``, and
  needs no ``eval``). ``/docs`` (Swagger UI) and ``/redoc`` load their bundles from
  cdn.jsdelivr.net and start them with one inline script: their policy allows that CDN and
  exactly that script, by its SHA-256 (computed from the page as served), not any inline one.
"""

from __future__ import annotations

import base64
import hashlib
import re

from starlette.types import ASGIApp, Message, Receive, Scope, Send

COMMON_HEADERS = (
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
)
APP_POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self'; font-src 'self' data:; "
    "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
DOCS_PATHS = frozenset({"/docs", "/redoc"})
CDN = "https://cdn.jsdelivr.net"
_INLINE_SCRIPT = re.compile(rb"<script(?![^>]*\bsrc=)[^>]*>(.*?)</script>", re.DOTALL)


def docs_policy(html: bytes) -> str:
    """The policy of a documentation page: its CDN, and its own inline scripts by hash."""
    hashes = " ".join(
        f"'sha256-{base64.b64encode(hashlib.sha256(body).digest()).decode()}'"
        for body in _INLINE_SCRIPT.findall(html)
    )
    return (
        f"default-src 'none'; script-src {CDN} {hashes}; style-src {CDN} "
        "https://fonts.googleapis.com 'unsafe-inline'; font-src https://fonts.gstatic.com; "
        "img-src 'self' data: https://fastapi.tiangolo.com https://cdn.redoc.ly; "
        "connect-src 'self'; worker-src blob:; base-uri 'none'; form-action 'none'; "
        "frame-ancestors 'none'"
    )


class SecurityHeaders:
    """Add :data:`COMMON_HEADERS` and a Content-Security-Policy to every HTTP response."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if scope["path"] in DOCS_PATHS:
            await self._documentation(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [
                    *message.get("headers", ()),
                    *COMMON_HEADERS,
                    (b"content-security-policy", APP_POLICY.encode()),
                ]
            await send(message)

        await self.app(scope, receive, with_headers)

    async def _documentation(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Hold a documentation page (a few kB) until complete, to hash its inline script."""
        start: Message | None = None
        body: list[bytes] = []

        async def buffered(message: Message) -> None:
            nonlocal start
            if message["type"] == "http.response.start":
                start = message
                return
            if message["type"] != "http.response.body" or start is None:
                await send(message)
                return
            body.append(message.get("body", b""))
            if message.get("more_body", False):
                return
            page = b"".join(body)
            start["headers"] = [
                *start.get("headers", ()),
                *COMMON_HEADERS,
                (b"content-security-policy", docs_policy(page).encode()),
            ]
            await send(start)
            await send({"type": "http.response.body", "body": page})

        await self.app(scope, receive, buffered)
