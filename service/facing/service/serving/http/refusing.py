"""What ``BodyLimit`` and ``BodyDeadline`` share: a body that fails while the app reads it is
answered with the refusal, whatever the app answers to the cut body or however it fails on it."""

from __future__ import annotations

from collections.abc import Callable

from starlette.responses import Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send


async def run_or_refuse(
    app: ASGIApp, scope: Scope, reading: Receive, receive: Receive, send: Send, failed: Callable[[], bool], refusal: Callable[[], Response]
) -> None:
    """Runs ``app`` on ``reading`` (a ``receive`` that may fail the body). Once ``failed()``, the
    client gets ``refusal()`` in place of the app's answer, unless that answer had begun already."""
    started = dropped = False

    async def checked_send(message: Message) -> None:
        nonlocal started, dropped
        if dropped:
            return
        if failed() and not started:  # the app's answer to a body it never got whole: the refusal instead
            dropped = started = True
            await refusal()(scope, receive, send)
            return
        started = started or message["type"] == "http.response.start"
        await send(message)

    try:
        await app(scope, reading, checked_send)
    except Exception:
        if not failed() or started:
            raise
        await refusal()(scope, receive, send)
