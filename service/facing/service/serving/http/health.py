"""Whether the server lives and serves, what it serves, and its Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from facing.core import errors
from facing.service.serving.http.deps import KnownParametersOnly, MetricsDep, RuntimeDep
from facing.service.serving.schemas import ModelOut, ServingOut, StatusOut, error_responses

router = APIRouter(dependencies=[KnownParametersOnly])


@router.get("/healthz", response_model=StatusOut, tags=["health"])
async def healthz() -> StatusOut:
    """The process is alive."""
    return StatusOut(status="ok")


@router.get("/readyz", response_model=StatusOut, responses=error_responses(503), tags=["health"])
async def readyz(runtime: RuntimeDep) -> StatusOut:
    """200 once the model is loaded and warmed up."""
    if not runtime.ready:
        raise errors.NotReady("the model is still loading")
    return StatusOut(status="ready")


@router.get("/v1/model", response_model=ModelOut, tags=["model"])
async def model_info(runtime: RuntimeDep) -> ModelOut:
    """What is served: the preset, detector and landmark pass in force, and the net's configuration, data and val metrics (its ONNX metadata)."""
    serving = ServingOut.of(runtime.settings, runtime.networks.detectors, runtime.networks.runs_on(), runtime.networks.head_card)
    return ModelOut(path=str(runtime.settings.server.model_path), serving=serving, **runtime.networks.classifier.describe())


@router.get("/metrics", tags=["observability"], response_class=Response)
async def prometheus_metrics(metrics: MetricsDep) -> Response:
    """Prometheus text format: requests, stage latencies, frames, streams, the model."""
    return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)
