"""FastAPI's validation errors as the API's own: a body's are 400s, a query's 422s."""

from __future__ import annotations

import anyio
from fastapi.exceptions import RequestValidationError

from facing.core import errors
from facing.service.serving.http.errors import STATUS_OF, body_error, validation_error


def test_every_error_class_has_a_status() -> None:
    def subclasses(cls: type[errors.FacingError]) -> set[type[errors.FacingError]]:
        return {s for c in cls.__subclasses__() for s in {c, *subclasses(c)}}

    missing = {c for c in subclasses(errors.FacingError) if c.__module__ == "facing.core.errors"} - set(STATUS_OF)
    assert not missing, missing


def test_a_body_that_is_not_json_or_empty_is_said_so() -> None:
    not_json = body_error([{"type": "json_invalid", "loc": ("body", 1), "msg": "JSON decode error", "ctx": {"error": "Expecting value"}}])
    assert isinstance(not_json, errors.InvalidRequest) and str(not_json) == "the body is not JSON: Expecting value (char 1)"
    empty = body_error([{"type": "missing", "loc": ("body",), "msg": "Field required"}])
    assert isinstance(empty, errors.EmptyBody)


def test_a_body_field_is_named_from_within_the_body() -> None:
    problem = body_error([{"type": "less_than_equal", "loc": ("body", "person", "orientation_class"), "msg": "Input should be ≤ 7"}])
    assert str(problem) == "person.orientation_class: Input should be ≤ 7"


def test_body_errors_are_400_and_query_errors_422() -> None:
    body = anyio.run(
        validation_error, None, RequestValidationError([{"type": "missing", "loc": ("body", "robot"), "msg": "Field required"}])
    )
    assert body.status_code == 400 and b'"robot: Field required"' in body.body
    query = anyio.run(validation_error, None, RequestValidationError([{"type": "int_parsing", "loc": ("query", "n"), "msg": "bad"}]))
    assert query.status_code == 422 and b"invalid_parameter" in query.body
