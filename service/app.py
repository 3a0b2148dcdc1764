"""The HTTP layer: FastAPI routes over the pipeline. Errors become status codes only here."""

from __future__ import annotations

import hmac
import logging
import time
from collections.abc import AsyncIterator, Mapping
from contextlib import asynccontextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import anyio
import numpy as np
from fastapi import FastAPI, Query, Request, WebSocket
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Mount, Route

from model.crop import cut_whole
from service import errors
from service.bodies import read_body, read_form
from service.boxes import parse_boxes
from service.classifier import OrientationClassifier
from service.detector import Detector
from service.detectors import build_detectors
from service.geometry import CameraModel
from service.imaging import IMAGE_TYPES, decode_image
from service.metrics import Metrics
from service.pipeline import analyse_frame, orientations_from_probabilities
from service.plan_routes import MapStore, add_goals, build_router, openapi_components, parse_robot
from service.schemas import CropsOut, FrameOut, ModelOut, StatusOut, error_responses, orientation_out
from service.settings import Settings
from service.stream import StreamSession

log = logging.getLogger("facing")

STATUS_OF: dict[type[errors.FacingError], int] = {
    errors.EmptyBody: 400,
    errors.InvalidImage: 400,
    errors.InvalidRequest: 400,
    errors.UnsupportedMediaType: 415,
    errors.PayloadTooLarge: 413,
    errors.ImageTooLarge: 413,
    errors.InvalidBoxes: 422,
    errors.NotFound: 404,
}
ERROR_RESPONSES = error_responses(400, 413, 415, 422)
FRAME_ERRORS = error_responses(400, 404, 413, 415, 422)  # 404: a map_id that is not stored


@dataclass
class Runtime:
    """What the routes need, built once in the lifespan and injected through app.state."""

    settings: Settings
    classifier: OrientationClassifier
    detector: Detector  # the default one
    detectors: dict[str, Detector]
    maps: MapStore
    # Frames decoded and analysed at once, REST and streams together: each holds a decoded image and
    # the detector's scratch, so this is what bounds the server's memory (README, "Limits").
    frame_slots: anyio.CapacityLimiter
    ready: bool = False
    active_streams: int = 0


OPEN_PATHS = frozenset({"/healthz", "/readyz", "/"})  # the page holds no secret: the user types the key into it
STATIC_DIR = Path(__file__).resolve().parent / "static"
DOCS_ASSETS = "/static/docs"  # Swagger UI's scripts and styles, served from the package


def is_open(path: str) -> bool:
    return path in OPEN_PATHS or path.startswith("/static/")


def route_label(app: FastAPI, scope: Mapping[str, Any], arrived: dict[str, Any]) -> str:
    """The route a request matched, as its path template: FastAPI's own routes say so in the scope;
    the docs, the OpenAPI document and the static mounts are matched again on the scope as it
    ``arrived`` (a 404 is "unmatched")."""
    route = scope.get("route")
    if route is not None:
        return str(route.path)
    for candidate in app.router.routes:
        if isinstance(candidate, Mount | Route) and candidate.matches(arrived)[0] is Match.FULL:
            return f"{candidate.path}/{{path}}" if isinstance(candidate, Mount) else candidate.path
    return "unmatched"


def authorised(settings: Settings, headers: Mapping[str, str], query: Mapping[str, str]) -> bool:
    """The API key, when one is set, as 'Authorization: Bearer KEY' (or ?access_token=KEY for
    WebSockets, which browsers cannot give headers)."""
    if settings.api_key is None:
        return True
    expected = settings.api_key.get_secret_value()
    given = headers.get("authorization", "")
    token = given[7:] if given.lower().startswith("bearer ") else query.get("access_token", "")
    return hmac.compare_digest(token.encode(), expected.encode())


def warm_up(runtime: Runtime) -> None:
    """One real pass through detector and net, so the first client does not pay for it."""
    blank = np.full((256, 128, 3), 127, dtype=np.uint8)
    analyse_frame(blank, runtime.classifier, runtime.detector)
    analyse_frame(blank, runtime.classifier, runtime.detector, boxes=np.array([[32.0, 32.0, 64.0, 160.0]]))


def parse_camera(text: str) -> CameraModel:
    try:
        return CameraModel.model_validate_json(text)
    except ValidationError as exc:
        problems = errors.validation_message(exc.errors(), "camera")
        raise errors.InvalidRequest(f"camera must be a JSON object with fx, fy, cx, cy, height_m and pitch_rad: {problems}") from exc


def error_response(status: int, code: str, message: str) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message}}, status_code=status)


async def parse_multipart(request: Request, body: bytes) -> tuple[bytes, str | None]:
    """The ``image`` file and the optional ``boxes`` field of a multipart/form-data body."""
    form = await read_form(request, body, max_parts=16)
    try:
        image = form.get("image")
        if image is None:
            raise errors.InvalidRequest("the multipart body has no 'image' field")
        image_bytes = await image.read() if isinstance(image, UploadFile) else image.encode()
        boxes = form.get("boxes")
        if isinstance(boxes, UploadFile):
            boxes_text: str | None = (await boxes.read()).decode("utf-8", errors="replace")
        else:
            boxes_text = boxes
        return image_bytes, boxes_text
    finally:
        await form.close()


async def parse_crops(request: Request, body: bytes, limit: int) -> list[bytes]:
    """The ``images`` files of a multipart body."""
    form = await read_form(request, body, max_parts=limit + 1)
    try:
        files = form.getlist("images")
        if not files:
            raise errors.InvalidRequest("the multipart body has no 'images' field")
        if len(files) > limit:
            raise errors.InvalidRequest(f"{len(files)} crops given; at most {limit} per request")
        return [await f.read() if isinstance(f, UploadFile) else f.encode() for f in files]
    finally:
        await form.close()


def build_map_store(settings: Settings) -> MapStore:
    """The map store, with the maps of ``maps_dir`` in it; a bad map file raises MapError."""
    store = MapStore(settings.max_maps, settings.max_map_cells)
    if settings.maps_dir is not None:
        store.load_directory(settings.maps_dir)
    return store


def create_app(
    settings: Settings,
    classifier: OrientationClassifier | None = None,
    detectors: dict[str, Detector] | None = None,
    maps: MapStore | None = None,
) -> FastAPI:
    """The app; the ONNX sessions are opened in the lifespan unless they are injected."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        model = classifier or OrientationClassifier.load(settings.model_path, settings.onnx_threads)
        detectors_by_name = detectors or build_detectors(settings)
        runtime = Runtime(
            settings=settings,
            classifier=model,
            detector=detectors_by_name[settings.detector],
            detectors=detectors_by_name,
            maps=maps or build_map_store(settings),
            frame_slots=anyio.CapacityLimiter(settings.max_concurrent_frames),
        )
        app.state.runtime = runtime
        await run_in_threadpool(warm_up, runtime)
        metrics.model.info({"path": str(settings.model_path), "version": model.metadata.get("facing.version", "unknown")})
        runtime.ready = True
        log.info("model %s loaded and warmed up; ready", settings.model_path)
        yield
        runtime.ready = False

    metrics = Metrics()

    # Swagger UI from the fastapi-offline package, not a CDN: /docs works where a robot has no internet.
    app = FastAPIOffline(
        static_url=DOCS_ASSETS,
        title="Facing",
        summary="Which way each person in a camera frame faces (8 classes of 45°, and a continuous angle).",
        version="0.1.0",
        lifespan=lifespan,
    )

    app.state.metrics = metrics
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"], allow_headers=["*"])

    @app.middleware("http")
    async def guard_and_count(request: Request, call_next: Any) -> Any:
        started = time.perf_counter()
        arrived = dict(request.scope)  # as it came: routing rewrites the scope's paths for mounts
        if not is_open(request.url.path) and not authorised(settings, request.headers, request.query_params):
            response = error_response(401, "unauthorized", "this server needs an API key: send 'Authorization: Bearer KEY'")
            response.headers["WWW-Authenticate"] = "Bearer"
        else:
            try:
                response = await call_next(request)
            except Exception:
                # Answered here rather than by Starlette's last-resort handler, which re-raises after
                # its 500 so that uvicorn drops the connection: a client reusing it saw a reset.
                response = internal_error(request)
        route = route_label(app, request.scope, arrived)
        metrics.requests.labels(route=route, status=str(response.status_code)).inc()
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

    @app.exception_handler(errors.FacingError)
    async def facing_error(_: Request, exc: errors.FacingError) -> JSONResponse:
        return error_response(STATUS_OF.get(type(exc), 400), exc.code, str(exc))

    @app.exception_handler(RequestValidationError)
    async def validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        return error_response(422, "invalid_request", errors.validation_message(exc.errors(), "request"))

    @app.exception_handler(StarletteHTTPException)
    async def http_error(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        return error_response(exc.status_code, "http_error", str(exc.detail))

    def internal_error(request: Request) -> JSONResponse:
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        metrics.internal_errors.labels(where="rest").inc()
        return error_response(500, "internal_error", "the server failed to process the request; it has been logged")

    @app.exception_handler(Exception)
    async def unexpected_error(request: Request, exc: Exception) -> JSONResponse:
        return internal_error(request)

    @app.get("/healthz", response_model=StatusOut, tags=["health"])
    async def healthz() -> StatusOut:
        """The process is alive."""
        return StatusOut(status="ok")

    @app.get("/readyz", response_model=StatusOut, responses=error_responses(503), tags=["health"])
    async def readyz(request: Request) -> Any:
        """200 once the model is loaded and warmed up."""
        runtime: Runtime | None = getattr(request.app.state, "runtime", None)
        if runtime is None or not runtime.ready:
            return error_response(503, "not_ready", "the model is still loading")
        return StatusOut(status="ready")

    @app.get("/v1/model", response_model=ModelOut, tags=["model"])
    async def model_info(request: Request) -> ModelOut:
        """The served model's configuration, data and val metrics, from its ONNX metadata."""
        runtime: Runtime = request.app.state.runtime
        return ModelOut(path=str(runtime.settings.model_path), **runtime.classifier.describe())

    @app.post(
        "/v1/frames",
        response_model=FrameOut,
        responses=FRAME_ERRORS,
        tags=["orientation"],
        openapi_extra={
            "requestBody": {
                "required": True,
                "content": {
                    "image/jpeg": {"schema": {"type": "string", "format": "binary"}},
                    "image/png": {"schema": {"type": "string", "format": "binary"}},
                    "multipart/form-data": {
                        "schema": {
                            "type": "object",
                            "required": ["image"],
                            "properties": {
                                "image": {"type": "string", "format": "binary"},
                                "boxes": {"type": "string", "description": "JSON list of [x, y, w, h] pixel boxes"},
                            },
                        }
                    },
                },
            }
        },
    )
    async def post_frame(
        request: Request,
        boxes: Annotated[str | None, Query(description="JSON list of [x, y, w, h] pixel boxes; skips detection")] = None,
        camera: Annotated[
            str | None, Query(description="JSON camera model (fx, fy, cx, cy, height_m, pitch_rad): adds floor positions")
        ] = None,
        robot: Annotated[
            str | None, Query(description="JSON robot pose in the map frame (x, y, yaw): with a camera model, adds a goal per person")
        ] = None,
        map_id: Annotated[str | None, Query(description="the stored map the goals are planned on (default: open floor)")] = None,
    ) -> FrameOut:
        """One JPEG or PNG in (raw body or multipart field ``image``), every person out.

        With ``boxes`` (query parameter or multipart field) detection is skipped and exactly
        those boxes are classified, in that order.
        """
        runtime: Runtime = request.app.state.runtime
        started = time.perf_counter()
        camera_model = parse_camera(camera) if camera is not None else runtime.settings.camera
        robot_pose = parse_robot(robot) if robot is not None else None
        if map_id is not None:
            runtime.maps.get(map_id)  # a missing map is a 404 before any work
        content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if content_type not in IMAGE_TYPES and content_type not in ("multipart/form-data", "application/octet-stream"):
            raise errors.UnsupportedMediaType(
                f"Content-Type {content_type or '(none)'} is not accepted: send image/jpeg, image/png or multipart/form-data with an 'image' field"
            )
        body = await read_body(request, runtime.settings.max_request_bytes)
        boxes_text = boxes
        if content_type == "multipart/form-data":
            image_bytes, form_boxes = await parse_multipart(request, body)
            if form_boxes is not None and boxes is not None:
                raise errors.InvalidRequest("boxes given twice, as a query parameter and as a form field; give them once")
            boxes_text = form_boxes if form_boxes is not None else boxes
        else:
            image_bytes = body

        def run() -> FrameOut:
            t_decode = time.perf_counter()
            image = decode_image(image_bytes, runtime.settings.max_pixels)
            decode_ms = (time.perf_counter() - t_decode) * 1000
            height, width = image.shape[:2]
            given = None if boxes_text is None else parse_boxes(boxes_text, width, height, runtime.settings.max_boxes)
            analysis = analyse_frame(image, runtime.classifier, runtime.detector, given, keypoint_kappa=runtime.settings.keypoint_kappa)
            analysis.timings_ms = {"decode": decode_ms, **analysis.timings_ms, "total": (time.perf_counter() - started) * 1000}
            metrics.observe_timings(analysis.timings_ms)
            metrics.persons.inc(len(analysis.persons))
            out = FrameOut.from_analysis(analysis, camera_model)
            if robot_pose is not None:
                add_goals(out, robot_pose, map_id, runtime.maps, runtime.settings.robot_radius_m)
            return out

        return await anyio.to_thread.run_sync(run, limiter=runtime.frame_slots)

    @app.post("/v1/crops", response_model=CropsOut, responses=ERROR_RESPONSES, tags=["orientation"])
    async def post_crops(request: Request) -> CropsOut:
        """Many pre-cut person crops (multipart fields ``images``), one orientation each, in order."""
        runtime: Runtime = request.app.state.runtime
        started = time.perf_counter()
        content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if content_type != "multipart/form-data":
            raise errors.UnsupportedMediaType("send multipart/form-data with one 'images' field per crop")
        body = await read_body(request, runtime.settings.max_request_bytes)
        crops = await parse_crops(request, body, runtime.settings.max_boxes)

        def run() -> CropsOut:
            images = [decode_image(data, runtime.settings.max_pixels) for data in crops]
            probabilities = runtime.classifier.classify(np.stack([cut_whole(image, runtime.classifier.config) for image in images]))
            orientations = orientations_from_probabilities(probabilities)
            metrics.persons.inc(len(orientations))
            return CropsOut(
                crops=[orientation_out(o) for o in orientations], timings_ms={"total": round((time.perf_counter() - started) * 1000, 3)}
            )

        return await anyio.to_thread.run_sync(run, limiter=runtime.frame_slots)

    app.include_router(build_router())
    default_openapi = app.openapi

    def openapi_with_components() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = default_openapi()
            schema.setdefault("components", {}).setdefault("schemas", {}).update(openapi_components())
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi_with_components  # type: ignore[method-assign]
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        """The live page: camera or video file → the stream → overlays."""
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    @app.get("/metrics", tags=["observability"], response_class=Response)
    async def prometheus_metrics() -> Response:
        """Prometheus text format: requests, stage latencies, frames, streams, the model."""
        return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)

    @app.websocket("/v1/stream")
    async def stream(websocket: WebSocket) -> None:
        runtime: Runtime = websocket.app.state.runtime
        await websocket.accept()
        if not authorised(settings, websocket.headers, websocket.query_params):
            await websocket.close(code=1008, reason="this server needs an API key")
            return
        if runtime.active_streams >= settings.max_streams:
            await websocket.close(code=1013, reason=f"too many streams: at most {settings.max_streams} at once; try again later")
            return
        runtime.active_streams += 1
        metrics.active_streams.inc()
        try:
            await StreamSession(websocket, runtime, metrics).run()
        finally:
            runtime.active_streams -= 1
            metrics.active_streams.dec()

    return app
