"""What every request passes: the API key, the count and the log line, the body size limit."""

from __future__ import annotations

import base64
import binascii
import hmac
import logging
import time
from collections.abc import Mapping, Sequence
from typing import Any
from urllib.parse import urlsplit

from fastapi import Request, Response
from pydantic import SecretStr
from starlette.datastructures import Headers
from starlette.middleware.base import BaseHTTPMiddleware, RequestResponseEndpoint
from starlette.routing import BaseRoute, Match, Mount, Route
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from facing.core import errors
from facing.service.serving.http.deps import URL_KEY_REFUSED
from facing.service.serving.http.errors import error_response, internal_error
from facing.service.serving.http.refusing import run_or_refuse
from facing.service.serving.metrics import Metrics

log = logging.getLogger("facing")

# Open with a key set: the probes, and the live page with its scripts (they hold no secret: the user
# types the key into the page). Everything else, /docs, /openapi.json and /metrics included, needs it.
OPEN_PATHS = frozenset({"/healthz", "/readyz", "/"})

# The WebSocket subprotocols of /v1/stream: a browser cannot set headers on a WebSocket, so the page
# offers [STREAM_PROTOCOL, KEY_PROTOCOL_PREFIX + base64url(key)]; the server echoes STREAM_PROTOCOL only
# (a browser fails a handshake whose answer names no protocol it offered), so the key is never echoed.
# base64url because a subprotocol must be an HTTP token, and a key may hold any character.
STREAM_PROTOCOL = "facing.v1"
KEY_PROTOCOL_PREFIX = "bearer."


def is_open(path: str) -> bool:
    return path in OPEN_PATHS or path.startswith("/static/")


def key_protocol(key: str) -> str:
    """The subprotocol that carries ``key`` (what page.js builds)."""
    return KEY_PROTOCOL_PREFIX + base64.urlsafe_b64encode(key.encode()).decode().rstrip("=")


def protocol_key(subprotocols: Sequence[str]) -> str | None:
    """The key an offered ``bearer.`` subprotocol carries; None when none is offered or it is not base64url."""
    for offered in subprotocols:
        if offered.startswith(KEY_PROTOCOL_PREFIX):
            encoded = offered[len(KEY_PROTOCOL_PREFIX) :]
            try:
                return base64.b64decode(encoded + "=" * (-len(encoded) % 4), altchars=b"-_", validate=True).decode()
            except (binascii.Error, UnicodeDecodeError):
                return None
    return None


def authorised(api_key: SecretStr | None, headers: Mapping[str, str], subprotocols: Sequence[str] = ()) -> bool:
    """The one check of HTTP and WebSocket alike: the API key, when one is set, as 'Authorization:
    Bearer KEY', or (WebSockets only, which browsers cannot give headers) as a ``bearer.`` subprotocol.
    Never from the URL: uvicorn's access log and proxies write URLs."""
    if api_key is None:
        return True
    given = headers.get("authorization", "")
    token = given[7:] if given.lower().startswith("bearer ") else protocol_key(subprotocols)
    return token is not None and hmac.compare_digest(token.encode(), api_key.get_secret_value().encode())


def unauthorised_message(query: Mapping[str, str]) -> str:
    if "access_token" in query:
        return URL_KEY_REFUSED
    return "this server needs an API key: send 'Authorization: Bearer KEY'"


def origin_allowed(origin: str | None, host: str | None, allowed: Sequence[str]) -> bool:
    """Whether a WebSocket from a page at ``origin`` may open: no Origin (not a browser), the server's
    own origin (the host and port of the Host header), or one of ``allowed`` (``cors_origins``).
    Browsers open WebSockets to any site without asking, so without this any page a user opens could
    stream from a server on the user's network (cross-site WebSocket hijacking). The scheme is not
    compared: behind a TLS proxy the page is https and the server sees ws; a Host without a port
    has the default port of the scheme the client used, which is the page's."""
    if origin is None:
        return True
    if "*" in allowed or origin.rstrip("/") in {a.rstrip("/") for a in allowed}:
        return True
    if host is None:
        return False
    try:
        seen = urlsplit(origin)
        served = urlsplit(f"//{host}")
        default = {"http": 80, "https": 443}.get(seen.scheme)
        seen_port, served_port = seen.port or default, served.port or default
    except ValueError:  # a port that is not a number
        return False
    return seen.hostname is not None and seen_port is not None and (seen.hostname, seen_port) == (served.hostname, served_port)


def route_label(routes: Sequence[BaseRoute], scope: Mapping[str, Any], arrived: Mapping[str, Any]) -> str:
    """The route a request matched, as its path template: FastAPI's own routes say so in the scope;
    the docs, the OpenAPI document and the static mounts are matched again on the scope as it ``arrived`` (a 404 is "unmatched")."""
    route = scope.get("route")
    if route is not None:
        return str(route.path)
    for candidate in routes:
        if isinstance(candidate, Mount | Route) and candidate.matches(dict(arrived))[0] is Match.FULL:
            return f"{candidate.path}/{{path}}" if isinstance(candidate, Mount) else candidate.path
    return "unmatched"


class GuardAndCount(BaseHTTPMiddleware):
    """401 without the API key; every request counted by route and status in /metrics and logged."""

    def __init__(self, app: ASGIApp, api_key: SecretStr | None, metrics: Metrics) -> None:
        super().__init__(app)
        self.api_key = api_key
        self.metrics = metrics

    async def dispatch(self, request: Request, call_next: RequestResponseEndpoint) -> Response:
        started = time.perf_counter()
        arrived = dict(request.scope)  # as it came: routing rewrites the scope's paths for mounts
        if not is_open(request.url.path) and not authorised(self.api_key, request.headers):
            response: Response = error_response(401, "unauthorized", unauthorised_message(request.query_params))
            response.headers["WWW-Authenticate"] = "Bearer"
        else:
            try:
                response = await call_next(request)
            except Exception:
                # Answered here rather than by Starlette's last-resort handler, which re-raises after
                # its 500 so that uvicorn drops the connection: a client reusing it saw a reset.
                response = internal_error(request)
        route = route_label(request.app.router.routes, request.scope, arrived)
        self.metrics.requests.labels(route=route, status=str(response.status_code)).inc()
        log.info(
            "%s %s %d",
            request.method,
            request.url.path,
            response.status_code,
            extra={
                "method": request.method,
                "path": request.url.path,
                "route": route,
                "status": response.status_code,
                "duration_ms": round((time.perf_counter() - started) * 1000, 2),
            },
        )
        return response


class BodyLimit:
    """413 ``payload_too_large`` for a body over ``limit`` bytes, as its Content-Length declares or
    as soon as the bytes received pass it. The app runs, so the request is routed and counted under
    its route, but reading the body fails, and whatever the app answers, the client gets the 413."""

    def __init__(self, app: ASGIApp, limit: int, json_limit: int | None = None) -> None:
        self.app = app
        self.limit = limit
        # JSON is parsed holding Python's lock, in a worker or not, so a big JSON body stalls every
        # other request while it parses: JSON bodies get a smaller limit than images (docs/limits.md).
        self.json_limit = limit if json_limit is None else min(json_limit, limit)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        is_json = headers.get("content-type", "").split(";")[0].strip().lower() == "application/json"
        limit = self.json_limit if is_json else self.limit
        declared = headers.get("content-length")
        over = declared is not None and declared.isdigit() and int(declared) > limit
        what = "a JSON body" if is_json else "the body"
        hint = "; upload a big map as map_server's yaml and image instead" if is_json and limit < self.limit else ""
        reason = (f"{what} is {declared} bytes; the limit is {limit}" if over else f"{what} is over the limit of {limit} bytes") + hint
        received = 0

        async def counting_receive() -> Message:
            nonlocal received, over
            if over:
                raise errors.PayloadTooLarge(reason)
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    over = True
                    raise errors.PayloadTooLarge(reason)
            return message

        await run_or_refuse(
            self.app, scope, counting_receive, receive, send, lambda: over, lambda: error_response(413, errors.PayloadTooLarge.code, reason)
        )
