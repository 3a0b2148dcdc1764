"""The FastAPI app: the lifespan that builds the runtime, the middleware, the handlers, the routers."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.concurrency import run_in_threadpool

from facing.core.classifier import OrientationClassifier
from facing.service.config.memory import memory_bound_mib
from facing.service.config.settings import Settings
from facing.service.foxglove.view import FoxgloveView
from facing.service.perception.detectors.base import Detector
from facing.service.planning.grid import REGION_CACHE
from facing.service.planning.maps import MapStore
from facing.service.serving.http import crops, frames, health, plan, stream
from facing.service.serving.http import maps as map_routes
from facing.service.serving.http.bodies import model_components
from facing.service.serving.http.connections import BodyDeadline, ClientGoneProbe, RequestSlots
from facing.service.serving.http.decoding import Decoder
from facing.service.serving.http.errors import add_handlers
from facing.service.serving.http.middleware import BodyLimit, GuardAndCount
from facing.service.serving.logs import redact_uvicorn_logs
from facing.service.serving.metrics import Metrics
from facing.service.serving.runtime import build_runtime
from facing.service.serving.schemas import ServingOut

log = logging.getLogger("facing")

STATIC_DIR = Path(__file__).resolve().parents[1] / "static"
DOCS_ASSETS = "/static/docs"  # Swagger UI's scripts and styles, served from the package


def openapi_with_error_bodies(app: FastAPI) -> dict[str, Any]:
    """The app's OpenAPI schema with a 422 on every route, as the ``ErrorOut`` body it is: every route
    refuses a parameter it does not read (``deps.known_parameters_only``), and FastAPI documents its
    own validation shape (``HTTPValidationError``), which this app never sends (``http/errors.py``)."""
    if app.openapi_schema is None:
        schema = get_openapi(title=app.title, version=app.version, summary=app.summary, routes=app.routes)
        error_out = {"$ref": "#/components/schemas/ErrorOut"}
        for methods in schema["paths"].values():
            for spec in methods.values():
                spec.setdefault("responses", {})["422"] = {
                    "description": "Unprocessable Entity: a parameter the route does not read, or a value it refuses",
                    "content": {"application/json": {"schema": error_out}},
                }
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        components.update({name: spec for name, spec in model_components().items() if name not in components})
        for name in ("HTTPValidationError", "ValidationError"):
            components.pop(name, None)
        app.openapi_schema = schema
    return app.openapi_schema


def create_app(
    settings: Settings,
    classifier: OrientationClassifier | None = None,
    detectors: dict[str, Detector] | None = None,
    maps: MapStore | None = None,
    foxglove: FoxgloveView | None = None,
) -> FastAPI:
    """The app; the ONNX sessions are opened in the lifespan unless they are injected."""
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        runtime = build_runtime(settings, classifier, detectors, maps, foxglove)
        app.state.runtime = runtime
        metrics.watch_frame_slots(runtime.frame_slots)
        REGION_CACHE.resize(settings.planner.grid_cache_bytes)  # the planner's inflated maps, bounded by bytes
        await run_in_threadpool(runtime.networks.warm_up)
        metrics.model.info(
            {"path": str(settings.server.model_path), "version": runtime.networks.classifier.metadata.get("facing.version", "unknown")}
        )
        runtime.ready = True
        log.info("model %s loaded and warmed up; ready", settings.server.model_path)
        networks = runtime.networks.runs_on()
        for network, provider in networks.items():
            metrics.networks.labels(network=network, provider=provider).set(1)
        log.info("serving with %s", ServingOut.of(settings, runtime.networks.detectors, networks, runtime.networks.head_card).describe())
        log.info("memory bound at these settings: %.0f MiB (docs/limits.md)", memory_bound_mib(settings))
        try:
            yield
        finally:
            runtime.ready = False
            runtime.close()

    # Swagger UI from the fastapi-offline package, not a CDN: /docs works where a robot has no internet.
    app = FastAPIOffline(
        static_url=DOCS_ASSETS,
        title="Facing",
        summary="Which way each person in a camera frame faces (8 classes of 45°, and a continuous angle).",
        version="0.1.0",
        lifespan=lifespan,
    )
    app.state.metrics = metrics
    app.state.decoder = Decoder(2 * settings.limits.max_concurrent_frames, settings.limits.decode_timeout_s)
    # The last added runs first: CORS, then the key and the count, then the body limit. CORS before the
    # key, as a browser's preflight (OPTIONS) never carries it, and so that a 401 carries CORS headers
    # the page can read.
    # Innermost: a body's deadline, then the request slots, which idle sockets do not take (http/connections.py).
    app.add_middleware(BodyDeadline, timeout_s=settings.limits.body_timeout_s)
    app.add_middleware(RequestSlots, limit=settings.limits.max_connections)
    app.add_middleware(BodyLimit, limit=settings.limits.max_request_bytes, json_limit=settings.limits.max_json_bytes)
    app.add_middleware(GuardAndCount, api_key=settings.server.api_key, metrics=metrics)
    if settings.server.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.server.cors_origins, allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(ClientGoneProbe)  # outermost, where receive is uvicorn's own (http/connections.py)
    redact_uvicorn_logs()  # uvicorn's access log writes URLs, a stray ?access_token= with them
    add_handlers(app)
    for module in (health, frames, crops, plan, map_routes, stream):
        app.include_router(module.router)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    app.openapi = lambda: openapi_with_error_bodies(app)  # type: ignore[method-assign]

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        """The live page: camera or video file → the stream → overlays."""
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    return app
