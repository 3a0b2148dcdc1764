"""``WS /v1/stream``: video frames in, one answer per processed frame out (``service/facing/service/serving/stream.py``)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, WebSocket

from facing.service.serving.http.deps import KnownParametersOnly, MetricsDep, RuntimeDep
from facing.service.serving.http.middleware import authorised
from facing.service.serving.protocol import protocol_schema
from facing.service.serving.stream import StreamSession

router = APIRouter(tags=["stream"])


@router.websocket("/v1/stream")
async def stream(websocket: WebSocket, runtime: RuntimeDep, metrics: MetricsDep) -> None:
    settings = runtime.settings
    await websocket.accept()
    if not authorised(settings.server.api_key, websocket.headers, websocket.query_params):
        await websocket.close(code=1008, reason="this server needs an API key")
        return
    if runtime.active_streams >= settings.stream.max_streams:
        await websocket.close(code=1013, reason=f"too many streams: at most {settings.stream.max_streams} at once; try again later")
        return
    runtime.active_streams += 1
    metrics.active_streams.inc()
    try:
        await StreamSession(websocket, runtime, metrics).run()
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
