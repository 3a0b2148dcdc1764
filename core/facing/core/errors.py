"""What can be wrong with a request, as plain exceptions the core raises.

The HTTP layer (``service/facing/service/serving/http/errors.py``) turns each into a status code and the JSON body
``{"error": {"code": ..., "message": ...}}``; nothing below it knows about HTTP.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any


class FacingError(Exception):
    """Base class: ``code`` is a stable machine-readable name, the message is for people."""

    code = "bad_request"


class EmptyBody(FacingError):
    code = "empty_body"


class UnsupportedMediaType(FacingError):
    code = "unsupported_media_type"


class InvalidImage(FacingError):
    code = "invalid_image"


class PayloadTooLarge(FacingError):
    code = "payload_too_large"


class ImageTooLarge(FacingError):
    code = "image_too_large"


class InvalidBoxes(FacingError):
    code = "invalid_boxes"


class InvalidRequest(FacingError):
    """The body is not what the route takes (not JSON, a broken form, a missing field)."""

    code = "invalid_request"


class InvalidParameter(FacingError):
    """A query or path parameter the route does not have, or one whose value is refused."""

    code = "invalid_parameter"


class NotFound(FacingError):
    code = "not_found"


class MapsFull(FacingError):
    """The map store holds as many maps, or as many cells, as the settings allow."""

    code = "maps_full"


class NotReady(FacingError):
    code = "not_ready"


class RequestTimeout(FacingError):
    """A request's body not received whole in time (the HTTP layer closes its connection)."""

    code = "request_timeout"


class Busy(FacingError):
    """As many requests in flight as the server takes at once."""

    code = "busy"


def validation_message(problems: Iterable[Mapping[str, Any]], whole: str = "body") -> str:
    """Pydantic's errors (``ValidationError.errors()``, FastAPI's too) as one line a person reads:
    ``where: what; where: what``, with ``whole`` naming the thing itself where the error has no place."""
    text = "; ".join(f"{'.'.join(str(p) for p in e.get('loc', ())) or whole}: {e.get('msg')}" for e in problems)
    return text or f"the {whole} is invalid"
