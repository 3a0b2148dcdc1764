"""``WS /v1/stream``: video frames in, one answer per processed frame out (``service/facing/service/serving/stream.py``)."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import APIRouter, WebSocket

from facing.service.serving.http.decoding import decoder_of
from facing.service.serving.http.deps import URL_KEY_REFUSED, KnownParametersOnly, MetricsDep, RuntimeDep
from facing.service.serving.http.errors import error_response
from facing.service.serving.http.middleware import STREAM_PROTOCOL, authorised, origin_allowed
from facing.service.serving.protocol import protocol_schema
from facing.service.serving.stream import StreamSession

log = logging.getLogger("facing")

router = APIRouter(tags=["stream"])


@router.websocket("/v1/stream")
async def stream(websocket: WebSocket, runtime: RuntimeDep, metrics: MetricsDep) -> None:
    settings = runtime.settings
    origin = websocket.headers.get("origin")
    if not origin_allowed(origin, websocket.headers.get("host"), settings.server.cors_origins):
        # Refused before the handshake: a page of another site never gets a socket. The 403 says why
        # where the server can send a body with it (uvicorn can); else it is a bare 403.
        refusal = f"a WebSocket from origin {origin!r} is refused: only this server's own origin and server.cors_origins may open one"
        log.warning("%s", refusal)
        if "websocket.http.response" in websocket.scope.get("extensions", {}):
            await websocket.send_denial_response(error_response(403, "forbidden_origin", refusal))
        else:
            await websocket.close(code=1008)
        return
    # Echo facing.v1 when the client offers it: a browser that offered subprotocols (the page, to carry
    # its key) fails a handshake whose answer names none of them; the key's own protocol is never echoed.
    offered = websocket.scope.get("subprotocols", [])
    await websocket.accept(subprotocol=STREAM_PROTOCOL if STREAM_PROTOCOL in offered else None)
    if not authorised(settings.server.api_key, websocket.headers, offered):
        reason = URL_KEY_REFUSED if "access_token" in websocket.query_params else "this server needs an API key"
        await websocket.close(code=1008, reason=reason[:123])  # a close reason is at most 123 bytes
        return
    if runtime.active_streams >= settings.stream.max_streams:
        await websocket.close(code=1013, reason=f"too many streams: at most {settings.stream.max_streams} at once; try again later")
        return
    runtime.active_streams += 1
    metrics.active_streams.inc()
    try:
        await StreamSession(websocket, runtime, metrics, decoder_of(websocket)).run()
    finally:
        runtime.active_streams -= 1
        metrics.active_streams.dec()


@router.get(
    "/v1/stream/schema",
    dependencies=[KnownParametersOnly],
    summary="The messages of WS /v1/stream, as JSON Schema (described in docs/stream-protocol.md)",
)
async def stream_schema() -> dict[str, Any]:
    """Every message a client sends on ``/v1/stream`` (frame headers, config) and the server
    answers (config acknowledgements, results, errors); docs/stream-protocol.md says what they mean."""
    return protocol_schema()
