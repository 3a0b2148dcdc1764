"""What every request passes: the API key, the count and the log line, the body size limit."""

from __future__ import annotations

import hmac
import logging
import time
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import Request, Response
from pydantic import SecretStr
from starlette.datastructures import Headers
from starlette.middleware.base import BaseHTTPMiddleware, RequestResponseEndpoint
from starlette.routing import BaseRoute, Match, Mount, Route
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from facing.core import errors
from facing.service.serving.http.errors import error_response, internal_error
from facing.service.serving.metrics import Metrics

log = logging.getLogger("facing")

OPEN_PATHS = frozenset({"/healthz", "/readyz", "/"})  # the page holds no secret: the user types the key into it


def is_open(path: str) -> bool:
    return path in OPEN_PATHS or path.startswith("/static/")


def authorised(api_key: SecretStr | None, headers: Mapping[str, str], query: Mapping[str, str]) -> bool:
    """The one check of HTTP and WebSocket alike: the API key, when one is set, as 'Authorization:
    Bearer KEY' (or ?access_token=KEY for WebSockets, which browsers cannot give headers)."""
    if api_key is None:
        return True
    expected = api_key.get_secret_value()
    given = headers.get("authorization", "")
    token = given[7:] if given.lower().startswith("bearer ") else query.get("access_token", "")
    return hmac.compare_digest(token.encode(), expected.encode())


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
        if not is_open(request.url.path) and not authorised(self.api_key, request.headers, request.query_params):
            response: Response = error_response(401, "unauthorized", "this server needs an API key: send 'Authorization: Bearer KEY'")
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

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = Headers(scope=scope).get("content-length")
        over = declared is not None and declared.isdigit() and int(declared) > self.limit
        reason = f"the body is {declared} bytes; the limit is {self.limit}" if over else f"the body is over the limit of {self.limit} bytes"
        received = 0
        started = refused = False

        async def counting_receive() -> Message:
            nonlocal received, over
            if over:
                raise errors.PayloadTooLarge(reason)
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.limit:
                    over = True
                    raise errors.PayloadTooLarge(reason)
            return message

        async def checked_send(message: Message) -> None:
            nonlocal started, refused
            if refused:
                return
            if over and not started:  # the app's answer to a body it never got whole: the 413 instead
                refused = started = True
                await self.refuse(reason, scope, receive, send)
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counting_receive, checked_send)
        except Exception:
            if not over or started:
                raise
            await self.refuse(reason, scope, receive, send)

    @staticmethod
    async def refuse(message: str, scope: Scope, receive: Receive, send: Send) -> None:
        await error_response(413, errors.PayloadTooLarge.code, message)(scope, receive, send)
