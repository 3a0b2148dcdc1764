"""JSON bodies validated where the route calls for it, not by FastAPI on the event loop.

Parsing and validating JSON holds Python's lock: a plan with an inline map of 261,000 cells, read by
FastAPI before the route ran, held the event loop for tens of milliseconds each, and four at once
raised ``/healthz``'s p99 to 75 ms. A route that may get such a body reads its bytes and validates
them in its worker with ``validated_json``; a refusal reads as FastAPI's own would.
"""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from facing.core import errors

Model = TypeVar("Model", bound=BaseModel)


def validated_json(model: type[Model], body: bytes) -> Model:
    """``body`` as ``model``: EmptyBody, or InvalidRequest saying what is not JSON or which field is wrong."""
    if not body.strip():
        raise errors.EmptyBody("the body is empty: send JSON")
    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        problems = exc.errors()
        invalid = next((p for p in problems if p["type"] == "json_invalid"), None)
        if invalid is not None:
            raise errors.InvalidRequest(f"the body is not JSON: {invalid.get('ctx', {}).get('error', invalid['msg'])}") from None
        raise errors.InvalidRequest(errors.validation_message(problems)) from None


SCHEMA_REF = "#/components/schemas/{model}"
READ_BY_ROUTES: dict[str, type[BaseModel]] = {}  # the models the routes read themselves, for the OpenAPI components


def json_body_schema(model: type[BaseModel]) -> dict[str, Any]:
    """The OpenAPI ``requestBody`` of a route that reads ``model`` itself (its ``openapi_extra``),
    naming the model's schema as FastAPI would have (``model_components`` adds it)."""
    READ_BY_ROUTES[model.__name__] = model
    return {
        "requestBody": {"required": True, "content": {"application/json": {"schema": {"$ref": SCHEMA_REF.format(model=model.__name__)}}}}
    }


def model_components() -> dict[str, Any]:
    """The OpenAPI component schemas of the models the routes read themselves, and of the models in them."""
    components: dict[str, Any] = {}
    for name, model in READ_BY_ROUTES.items():
        schema = model.model_json_schema(ref_template=SCHEMA_REF)
        components.update(schema.pop("$defs", {}))
        components[name] = schema
    return components
