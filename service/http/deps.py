"""What routes take besides their parameters: the runtime, the metrics, the body's media type."""

from __future__ import annotations

from collections.abc import Collection
from typing import Annotated

from fastapi import Depends, Request
from starlette.requests import HTTPConnection

from facing.service import errors
from facing.service.metrics import Metrics
from facing.service.runtime import Runtime


# An HTTPConnection rather than a Request, so that the WebSocket route takes them too.
def get_runtime(request: HTTPConnection) -> Runtime:
    """The runtime the lifespan built; 503 until it has."""
    runtime: Runtime | None = getattr(request.app.state, "runtime", None)
    if runtime is None:
        raise errors.NotReady("the model is still loading")
    return runtime


def get_metrics(request: HTTPConnection) -> Metrics:
    metrics: Metrics = request.app.state.metrics
    return metrics


RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]


def media_type(request: Request) -> str:
    """The Content-Type without its parameters, in lower case; '' when there is none."""
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


class Accepts:
    """A dependency refusing a body of any other media type with 415 (``refusal`` may name the one
    given as ``{content_type}``); it gives the media type to the route."""

    def __init__(self, media_types: Collection[str], refusal: str) -> None:
        self.media_types = frozenset(media_types)
        self.refusal = refusal

    def __call__(self, request: Request) -> str:
        given = media_type(request)
        if given not in self.media_types:
            raise errors.UnsupportedMediaType(self.refusal.format(content_type=given or "(none)"))
        return given
