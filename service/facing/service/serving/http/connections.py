"""What an idle or slow client may hold: the headers and the body each within a time, and the
request slots counted over requests that have arrived, not over sockets, so that idle sockets
cannot make the server answer 503 and health and readiness are answered whatever the load."""

from __future__ import annotations

import asyncio
import logging
from asyncio import TimerHandle

import anyio
from starlette.responses import Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from facing.core import errors
from facing.service.serving.http.errors import facing_response
from facing.service.serving.http.refusing import run_or_refuse

log = logging.getLogger("facing")

EXEMPT_PATHS = frozenset({"/healthz", "/readyz"})  # cheap, bodiless: a probe must not fail because clients are busy


class HeaderDeadline(HttpToolsProtocol):
    """uvicorn's httptools protocol, closing a connection that has not sent a whole request's headers
    within ``header_timeout_s`` of opening (or, kept alive, of starting its next request): uvicorn
    has no such option, and without it a socket that never sends a byte stays open for good.
    Between requests uvicorn's own keep-alive timeout applies."""

    header_timeout_s = 10.0
    header_timer: TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self.arm()

    def on_message_begin(self) -> None:
        super().on_message_begin()
        if self.header_timer is None:  # the next request of a kept-alive connection
            self.arm()

    def on_headers_complete(self) -> None:
        self.disarm()
        super().on_headers_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self.disarm()
        super().connection_lost(exc)

    def arm(self) -> None:
        self.disarm()
        self.header_timer = self.loop.call_later(self.header_timeout_s, self.headers_too_slow)

    def disarm(self) -> None:
        if self.header_timer is not None:
            self.header_timer.cancel()
            self.header_timer = None

    def headers_too_slow(self) -> None:
        self.header_timer = None
        if not self.transport.is_closing():
            log.info("closed a connection from %s: no whole request headers within %g s", self.client, self.header_timeout_s)
            self.transport.close()


def http_protocol(header_timeout_s: float) -> type[HttpToolsProtocol]:
    """The protocol class to give ``uvicorn.Config(http=...)``, with this header timeout."""

    class Protocol(HeaderDeadline):
        pass

    Protocol.header_timeout_s = header_timeout_s
    return Protocol


class RequestSlots:
    """503 past ``limit`` HTTP requests in flight (a body each, at most: what the memory bound
    counts), /healthz and /readyz exempt. uvicorn's ``limit_concurrency`` counted open sockets
    instead, so 63 that never sent a byte made every route, the probes too, answer 503."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit
        self.in_flight = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["path"] in EXEMPT_PATHS:
            await self.app(scope, receive, send)
            return
        if self.in_flight >= self.limit:
            response = facing_response(
                errors.Busy(f"the server is handling its limit of {self.limit} requests at once (limits.max_connections); retry shortly")
            )
            response.headers["Retry-After"] = "1"
            await response(scope, receive, send)
            return
        self.in_flight += 1
        try:
            await self.app(scope, receive, send)
        finally:
            self.in_flight -= 1


class BodyDeadline:
    """408 ``request_timeout`` for a body not received whole within ``timeout_s`` of its headers
    (a body sent at 1 byte/s was read for as long as it came), and the connection closed, since the
    rest of the body would otherwise be read as the next request. Like ``BodyLimit``, reading fails
    and whatever the app answers, the client gets the 408."""

    def __init__(self, app: ASGIApp, timeout_s: float) -> None:
        self.app = app
        self.timeout_s = timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        deadline = anyio.current_time() + self.timeout_s
        reason = f"the request body was not received whole within {self.timeout_s:g} s of its headers (limits.body_timeout_s)"
        whole = late = False

        async def timed_receive() -> Message:
            nonlocal whole, late
            if whole:  # past the body only a disconnect is left to receive: no deadline on that
                return await receive()
            if late:
                raise TimeoutError(reason)
            with anyio.move_on_after(max(deadline - anyio.current_time(), 0)) as timer:
                message = await receive()
            if timer.cancelled_caught:
                late = True
                raise TimeoutError(reason)
            whole = message["type"] != "http.request" or not message.get("more_body", False)
            return message

        await run_or_refuse(self.app, scope, timed_receive, receive, send, lambda: late, lambda: self.refusal(reason))

    @staticmethod
    def refusal(message: str) -> Response:
        response = facing_response(errors.RequestTimeout(message))
        response.headers["Connection"] = "close"
        return response


CLIENT_GONE = "facing.client_gone"  # the scope's key of ``ClientGoneProbe``'s check


class ClientGoneProbe:
    """Puts in each HTTP request's scope a check of whether its client has closed the connection, to
    be awaited once the body has been read. Starlette's ``request.is_disconnected()`` cannot see it
    through a ``BaseHTTPMiddleware`` (its receive runs in a task group, and the cancelled scope that
    makes the check instant loses the message), so this must be the outermost layer, where receive is
    uvicorn's own: once the client is gone it answers ``http.disconnect`` without waiting, and
    otherwise the cancelled scope ends the wait at once."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":

            async def client_gone() -> bool:
                message: Message = {}
                with anyio.CancelScope() as instant:
                    instant.cancel()
                    message = await receive()
                return message.get("type") == "http.disconnect"

            scope[CLIENT_GONE] = client_gone
        await self.app(scope, receive, send)
