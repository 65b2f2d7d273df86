"""Cross-site protection, whether or not a bearer token is set: a Host allow-list (pure ASGI
middleware, every request) and a check of every write (a dependency of the API's routes, so
an unknown route or method still answers 404 or 405).

Two attacks from a web page that a browser on the API's machine (or network) opens:

* **DNS rebinding**: a page of ``evil.example`` re-points its name to 127.0.0.1 and then reads
  and writes the API as its own origin. Its requests name ``evil.example`` in ``Host``, so a
  request whose ``Host`` is not one of ``DRIVETUNE_ALLOWED_HOSTS`` (port ignored; loopback
  names by default), or that has no ``Host`` or an empty one, is refused with 400. ``/healthz``
  and ``/readyz`` are exempt: they reveal nothing, and an orchestrator's probe names the pod's
  address.
* **Cross-site writes**: a page may send a "simple" request (a form post, or ``fetch`` with
  ``Content-Type: text/plain`` and no custom header) to any origin without a CORS preflight;
  the browser only hides the answer. ``POST /studies/{id}/cancel`` has no body, so it was one.
  A request with an unsafe method (anything but GET, HEAD, OPTIONS) is therefore refused with
  403 unless

  - it declares a JSON body (``Content-Type: application/json`` or ``…+json``) or carries an
    ``X-Requested-With`` header — neither can be sent cross-origin without a preflight, which
    this API never grants (it sends no CORS headers);
  - its ``Origin``, when the browser sends one, is this server's own (scheme-less
    ``host[:port]`` equal to ``Host``; ``null`` is refused);
  - its ``Sec-Fetch-Site``, when sent, is ``same-origin`` or ``none`` (typed by the user).

  The dashboard's own ``fetch`` calls and :class:`drivetune.client.ApiClient` send
  ``X-Requested-With``; tools such as curl send no ``Origin``, so only the content type or
  the header is asked of them.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from urllib.parse import urlsplit

from fastapi import Request
from starlette.types import ASGIApp, Receive, Scope, Send

from drivetune.service.api.errors import ApiProblem
from drivetune.service.api.limits import send_problem

log = logging.getLogger(__name__)

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
UNCHECKED_PATHS = frozenset({"/healthz", "/readyz"})
WRITE_HEADER = "X-Requested-With"
"""The custom header that marks a write as sent by a script of this origin (or no browser)."""

_DEFAULT_PORTS = {"http": "80", "https": "443"}


def host_name(authority: str) -> str:
    """The host name of a ``Host`` value or URL authority: lower case, port and IPv6 brackets
    removed (``[::1]:8000`` → ``::1``)."""
    authority = authority.strip().lower()
    if authority.startswith("["):
        return authority[1:].partition("]")[0]
    return authority.rpartition(":")[0] if authority.count(":") == 1 else authority


def _normalised_authority(authority: str, scheme: str) -> str:
    authority = authority.strip().lower()
    default = _DEFAULT_PORTS.get(scheme)
    if default and authority.endswith(f":{default}"):
        return authority[: -len(default) - 1]
    return authority


class HostGuard:
    """Refuse a request for a host not allowed, or with no ``Host``, with a 400 problem.

    Parameters
    ----------
    app
        The application.
    allowed_hosts
        Host names the API answers to (lower case, no port); ``*`` allows any.
    """

    def __init__(self, app: ASGIApp, allowed_hosts: Iterable[str]) -> None:
        self.app = app
        self.allowed_hosts = frozenset(allowed_hosts)
        self.any_host = "*" in self.allowed_hosts

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        if scope["path"] not in UNCHECKED_PATHS:
            host = next((v for k, v in scope["headers"] if k == b"host"), b"").decode("latin-1")
            refusal = self._host_refusal(host)
            if refusal is not None:
                log.info("refused %s %s: %s", scope.get("method", "WS"), scope["path"], refusal)
                await send_problem(scope, send, 400, refusal, kind="host-not-allowed")
                return
        await self.app(scope, receive, send)

    def _host_refusal(self, host: str) -> str | None:
        if not host.strip():
            return "the request has no Host header"
        if self.any_host or host_name(host) in self.allowed_hosts:
            return None
        return (
            f"Host {host_name(host)!r} is not one this server answers to (DRIVETUNE_ALLOWED_HOSTS)"
        )


async def refuse_cross_site_writes(request: Request) -> None:
    """Refuse a write (unsafe method) that a page of another site could have sent.

    Raises
    ------
    ApiProblem
        403 naming the reason (see the module's docstring).
    """
    if request.method in SAFE_METHODS:
        return
    refusal = _cross_site_refusal(request.headers, request.url.scheme)
    if refusal is not None:
        log.info("refused %s %s: %s", request.method, request.url.path, refusal)
        raise ApiProblem(403, refusal, kind="cross-site-request")


def _cross_site_refusal(headers: Mapping[str, str], scheme: str) -> str | None:
    host = headers.get("host", "")
    fetch_site = headers.get("sec-fetch-site")
    if fetch_site is not None and fetch_site not in ("same-origin", "none"):
        return f"a {fetch_site} request may not write (Sec-Fetch-Site)"
    origin = headers.get("origin")
    if origin is not None:
        parts = urlsplit(origin)
        if origin == "null" or not parts.netloc:
            return "a write from an opaque origin (Origin: null) is refused"
        if _normalised_authority(parts.netloc, parts.scheme) != _normalised_authority(host, scheme):
            return f"a write from another origin ({origin}) is refused"
    media_type = headers.get("content-type", "").split(";", 1)[0].strip().lower()
    is_json = media_type == "application/json" or media_type.endswith("+json")
    if not is_json and WRITE_HEADER.lower() not in headers:
        return (
            f"a write must send Content-Type: application/json or an {WRITE_HEADER} header "
            "(a cross-site form or simple request is refused)"
        )
    return None
