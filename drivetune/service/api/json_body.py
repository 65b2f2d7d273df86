"""Strict JSON request bodies (pure ASGI middleware): 400 for what ``json.loads`` lets through.

Text that is not UTF-8 (RFC 8259 §8.1; a byte order mark is ignored), duplicate keys, lone
UTF-16 surrogates and nesting beyond :data:`~drivetune.strict_json.MAX_DEPTH`
(:mod:`drivetune.strict_json`, the decoder every file a command reads goes through too). A body
the app would decode as JSON (a JSON media type, or none) is checked here before the route
sees it, and refused with a 400 problem naming where the fault is; anything ``json.loads``
itself refuses is left to the route's own parser (422), so the two never disagree (``NaN`` and
``Infinity`` pass here: the models refuse them naming the field).
"""

from __future__ import annotations

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from drivetune.service.api.limits import send_problem
from drivetune.strict_json import InvalidJson, decode_utf8, loads


def check_json_body(body: bytes) -> None:
    """Refuse a body that is not UTF-8, or that decodes as JSON but has duplicate keys, lone
    surrogates or deep nesting.

    Parameters
    ----------
    body
        The raw request body.

    Raises
    ------
    InvalidJson
        Naming the fault and where it is. A body that is not JSON at all passes (the route's
        parser answers it), except one nested so deep that decoding it exhausts recursion.
    """
    text = decode_utf8(body)  # UTF-8 only (RFC 8259 §8.1); a byte order mark is ignored
    try:
        loads(text, constants=True)
    except InvalidJson:
        raise
    except ValueError:  # not JSON (or a number of more than 4,300 digits): the route says so
        return


def _is_json(scope: Scope) -> bool:
    """Whether FastAPI would decode this request's body as JSON (a JSON type, or none)."""
    for name, value in scope.get("headers", ()):
        if name == b"content-type":
            media_type = value.split(b";", 1)[0].strip().lower()
            return bool(media_type == b"application/json" or media_type.endswith(b"+json"))
    return True


class StrictJsonBody:
    """Read a JSON request body in full, refuse it with 400 when :func:`check_json_body` does,
    else hand it to the app unchanged. Install inside :class:`~.limits.BodySizeLimit`, which
    bounds what is read here."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD") or not _is_json(scope):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        try:
            while True:
                message = await receive()
                if message["type"] != "http.request":  # the client left: nothing to answer
                    return
                chunks.append(message.get("body", b""))
                if not message.get("more_body", False):
                    break
        except HTTPException as exc:  # the size or time limit of the body
            await send_problem(scope, send, exc.status_code, str(exc.detail), exc.headers)
            return
        body = b"".join(chunks)
        try:
            check_json_body(body)
        except InvalidJson as exc:
            await send_problem(scope, send, 400, f"invalid JSON body: {exc}", kind="invalid-json")
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)
