"""Errors as HTTP answers: each ``FacingError`` has its status, and every refusal the JSON body
``{"error": {"code": ..., "message": ...}}``."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.formparsers import MultiPartException

from facing.core import errors
from facing.service.serving.http.deps import media_refusal

log = logging.getLogger("facing")

STATUS_OF: dict[type[errors.FacingError], int] = {
    errors.EmptyBody: 400,
    errors.InvalidImage: 400,
    errors.InvalidRequest: 400,
    errors.InvalidParameter: 422,
    errors.UnsupportedMediaType: 415,
    errors.PayloadTooLarge: 413,
    errors.ImageTooLarge: 413,
    errors.InvalidBoxes: 422,
    errors.NotFound: 404,
    errors.MapsFull: 507,  # Insufficient Storage: the store's bounds, not the request, say no
    errors.NotReady: 503,
    errors.RequestTimeout: 408,  # answered by http/connections.py, which reads no body past it
    errors.Busy: 503,  # likewise: past limits.max_connections requests in flight
}


def error_response(status: int, code: str, message: str) -> JSONResponse:
    return JSONResponse({"error": {"code": code, "message": message}}, status_code=status)


def facing_response(exc: errors.FacingError) -> JSONResponse:
    return error_response(STATUS_OF.get(type(exc), 400), exc.code, str(exc))


def body_error(problems: Sequence[Mapping[str, Any]]) -> errors.FacingError:
    """What FastAPI found wrong with a body it parsed for a route, as the 400 the route's own checks
    give: the places within the body, not under ``body``."""
    within = [{**p, "loc": tuple(p["loc"])[1:]} for p in problems]
    for problem in within:
        if problem["type"] == "json_invalid":
            return errors.InvalidRequest(f"the body is not JSON: {problem['ctx']['error']} (char {problem['loc'][0]})")
        if problem["type"] == "missing" and not problem["loc"]:
            return errors.EmptyBody("the body is empty: send JSON")
    return errors.InvalidRequest(errors.validation_message(within))


async def facing_error(_: Request, exc: errors.FacingError) -> JSONResponse:
    return facing_response(exc)


async def validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
    problems = exc.errors()
    if problems and all(tuple(p["loc"])[:1] == ("body",) for p in problems):
        return facing_response(body_error(problems))
    return facing_response(errors.InvalidParameter(errors.validation_message(problems, "request")))


def unreadable_body(exc: StarletteHTTPException) -> errors.FacingError | None:
    """The 400 that Starlette (a broken multipart form) or FastAPI (any other failure to read a body
    for a route) raise, as the route's own refusal; None for any other HTTP exception."""
    if exc.status_code != 400:
        return None
    if isinstance(exc.__context__, MultiPartException):
        return errors.InvalidRequest(f"the multipart body cannot be parsed: {exc.detail}")
    if isinstance(exc.__cause__, errors.FacingError):  # the body limit, from receive
        return exc.__cause__
    if exc.__cause__ is not None:
        return errors.InvalidRequest(f"the body cannot be parsed: {exc.__cause__}")
    return None


async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    refusal = unreadable_body(exc)
    if refusal is not None:  # a body of a media type the route refuses says so, not how it failed to parse
        refusal = media_refusal(request) or refusal
    return facing_response(refusal) if refusal else error_response(exc.status_code, "http_error", str(exc.detail))


def internal_error(request: Request) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path)
    request.app.state.metrics.internal_errors.labels(where="rest").inc()
    return error_response(500, "internal_error", "the server failed to process the request; it has been logged")


async def unexpected_error(request: Request, _: Exception) -> JSONResponse:
    return internal_error(request)


def add_handlers(app: FastAPI) -> None:
    app.exception_handler(errors.FacingError)(facing_error)
    app.exception_handler(RequestValidationError)(validation_error)
    app.exception_handler(StarletteHTTPException)(http_error)
    app.exception_handler(Exception)(unexpected_error)
