"""What routes take besides their parameters: the runtime, the metrics, the body's media type."""

from __future__ import annotations

from collections.abc import Collection
from typing import Annotated

from fastapi import Depends, Request
from fastapi.dependencies.models import Dependant
from starlette.requests import HTTPConnection

from facing.core import errors
from facing.service.serving.metrics import Metrics
from facing.service.serving.runtime import Runtime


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


def query_names(dependant: Dependant) -> set[str]:
    """The query parameters a route reads, its dependencies' included, by the names clients give."""
    names = {param.alias for param in dependant.query_params}
    for dependency in dependant.dependencies:
        names |= query_names(dependency)
    return names


# The answer to a key given in the URL, the key's place before it left URLs: logs and proxies write them.
URL_KEY_REFUSED = "the API key is no longer taken as ?access_token= (URLs end up in logs): send 'Authorization: Bearer KEY'"


def known_parameters_only(request: Request) -> None:
    """A query parameter the route does not read is refused, naming the ones it reads: a misspelt
    ``boxs`` must not silently run the detector on the whole frame. ``access_token``, the key's place
    before it left URLs (which logs write), gets its own answer, saying where the key goes now."""
    route = request.scope.get("route")
    dependant = getattr(route, "dependant", None)
    if dependant is None:
        return
    if "access_token" in request.query_params:
        raise errors.InvalidParameter(URL_KEY_REFUSED)
    known = query_names(dependant)
    unknown = sorted(set(request.query_params) - known)
    if unknown:
        takes = ", ".join(sorted(known)) or "none"
        raise errors.InvalidParameter(
            f"unknown query parameter{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}: "
            f"{request.method} {route.path} takes {takes}"  # type: ignore[union-attr]
        )


KnownParametersOnly = Depends(known_parameters_only)
RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]


# What curl sends with --data-binary unless given a Content-Type; no route takes it.
FORM_URLENCODED = "application/x-www-form-urlencoded"


def media_type(request: Request) -> str:
    """The Content-Type without its parameters, in lower case; '' when there is none."""
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


class Accepts:
    """A dependency refusing a body of any other media type with 415, saying what to ``send``
    (and, for what curl sends unless told, what to give ``curl``); it gives the media type to the route."""

    def __init__(self, media_types: Collection[str], send: str, curl: str) -> None:
        self.media_types = frozenset(media_types)
        self.send = send
        self.curl = curl

    def __call__(self, request: Request) -> str:
        given = media_type(request)
        if given not in self.media_types:
            refusal = f"Content-Type {given or '(none)'} is not accepted: send {self.send}"
            if given == FORM_URLENCODED:
                refusal += f" (curl sends {FORM_URLENCODED} for --data-binary unless told otherwise: {self.curl})"
            raise errors.UnsupportedMediaType(refusal)
        return given


def media_refusal(request: Request) -> errors.UnsupportedMediaType | None:
    """The 415 that the matched route's ``Accepts`` gives this request's media type, or None.

    A body is parsed before any dependency runs, so a body of a type the route refuses (a JPEG
    that curl labelled a form) fails to parse first; the error handlers ask this, so the client
    hears what is wrong (the header) rather than what parsing made of it ("too many fields")."""
    dependant = getattr(request.scope.get("route"), "dependant", None)
    for dependency in getattr(dependant, "dependencies", []):
        if isinstance(dependency.call, Accepts):
            try:
                dependency.call(request)
            except errors.UnsupportedMediaType as refusal:
                return refusal
    return None
