"""Who may reach the API from where: a ``Host`` allow-list and the CORS origins (``SLEDYNE_ALLOWED_HOSTS``,
``SLEDYNE_CORS_ORIGINS``), both loopback by default.

A browser page from any web site can make requests to a name its attacker controls and then re-point that
name at 127.0.0.1 (DNS rebinding): the requests reach a local API with the attacker's name in ``Host``.
Serving only the names the API is meant to be reached by refuses them (400, a problem document). CORS is
the other direction: which pages' scripts may read the API's answers; by default only pages served from
this machine (the viewer, a notebook), any port. Keys travel in a header, never in cookies, so no
credentials are allowed cross-origin.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from fastapi.middleware.cors import CORSMiddleware
from starlette._utils import parse_host_header
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from api.problems import MEDIA_TYPE

# What a browser script may send and read (the API's own headers; the rest are CORS-safelisted).
ALLOWED_HEADERS = ("X-API-Key", "Content-Type", "Idempotency-Key", "If-None-Match", "Accept")
EXPOSED_HEADERS = ("Location", "ETag", "Retry-After", "Link", "Idempotent-Replayed")
METHODS = ("GET", "HEAD", "POST", "DELETE")


def host_name(host: str) -> str:
    """A host name as it appears in a Host header: lower case, IPv6 literals in brackets."""
    host = host.strip().lower()
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


class AllowedHosts:
    """Refuses requests whose ``Host`` header names none of ``hosts`` (any port) with 400 problem+json.
    ``*.example.org`` matches the domain's subdomains, ``*`` anything."""

    def __init__(self, app: ASGIApp, hosts: Sequence[str]):
        self.app = app
        self.any = "*" in hosts
        self.exact = {host_name(h) for h in hosts if not h.startswith("*.")}
        self.suffixes = tuple(host_name(h)[1:] for h in hosts if h.startswith("*."))

    def allowed(self, header: str | None) -> bool:
        parsed = parse_host_header(header)
        if parsed is None:
            return False
        host = parsed.host.lower()
        return host in self.exact or (bool(self.suffixes) and host.endswith(self.suffixes))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.any or scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        header = Headers(scope=scope).get("host")
        if self.allowed(header):
            await self.app(scope, receive, send)
            return
        import json

        body = json.dumps(
            {
                "type": "urn:sledyne:problem:host-not-allowed",
                "title": "Host not allowed",
                "status": 400,
                "detail": f"this API is not served as {header!r}; the names it is served as are set by "
                "SLEDYNE_ALLOWED_HOSTS",
            }
        ).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 400,
                "headers": [(b"content-type", MEDIA_TYPE.encode()), (b"content-length", str(len(body)).encode())],
            }
        )
        await send({"type": "http.response.body", "body": body})


def origin_regex(origins: Sequence[str]) -> str | None:
    """One regular expression for origins like ``https://sled.example.org`` or ``http://localhost:*``
    (``:*`` any port or none); None for no origin at all."""
    parts = []
    for origin in origins:
        origin = origin.strip().rstrip("/")
        if origin == "*":
            return ".*"
        any_port = origin.endswith(":*")
        base = re.escape(origin.removesuffix(":*").lower())
        parts.append(base + (r"(?::\d+)?" if any_port else ""))
    return f"(?:{'|'.join(parts)})" if parts else None


def install(app, *, allowed_hosts: Sequence[str], cors_origins: Sequence[str]) -> None:
    """Add the CORS and Host middlewares (the Host check outermost: a refused host gets nothing else)."""
    regex = origin_regex(cors_origins)
    if regex is not None:
        app.add_middleware(
            CORSMiddleware,
            allow_origin_regex=regex,
            allow_methods=METHODS,
            allow_headers=ALLOWED_HEADERS,
            expose_headers=EXPOSED_HEADERS,
            allow_credentials=False,
        )
    app.add_middleware(AllowedHosts, hosts=list(allowed_hosts))
