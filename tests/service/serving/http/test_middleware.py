"""The body size limit, the API key and the route labels, on small ASGI apps."""

from __future__ import annotations

import anyio
from pydantic import SecretStr
from starlette.requests import Request
from starlette.responses import JSONResponse, PlainTextResponse
from starlette.routing import Mount, Route
from starlette.types import Receive, Scope, Send

from facing.service.serving.http.middleware import BodyLimit, authorised, key_protocol, route_label
from tests.service.serving.http.asgi import call


async def echo_length(scope: Scope, receive: Receive, send: Send) -> None:
    """Reads the whole body and answers with its length; a failed read is a 400, as FastAPI's."""
    try:
        body = await Request(scope, receive).body()
    except Exception:
        await PlainTextResponse("cannot read the body", status_code=400)(scope, receive, send)
        return
    await JSONResponse({"length": len(body)})(scope, receive, send)


def test_a_body_within_the_limit_passes() -> None:
    answer = anyio.run(call, BodyLimit(echo_length, limit=10), "POST", "/", [b"12345", b"67890"])
    assert answer.status == 200 and answer.json() == {"length": 10}


def test_a_declared_length_over_the_limit_is_refused_before_a_byte_is_read() -> None:
    answer = anyio.run(call, BodyLimit(echo_length, limit=10), "POST", "/", [b"x" * 11], [("Content-Length", "11")])
    assert answer.status == 413 and answer.chunks_read == 0
    assert answer.json() == {"error": {"code": "payload_too_large", "message": "the body is 11 bytes; the limit is 10"}}


def test_a_streamed_body_is_refused_once_it_passes_the_limit_whatever_the_app_answers() -> None:
    answer = anyio.run(call, BodyLimit(echo_length, limit=10), "POST", "/", [b"x" * 6, b"x" * 6, b"x" * 6])
    assert answer.status == 413 and answer.chunks_read == 2  # the third chunk is never asked for
    assert answer.json()["error"] == {"code": "payload_too_large", "message": "the body is over the limit of 10 bytes"}
    assert sum(m["type"] == "http.response.start" for m in answer.messages) == 1  # the app's own 400 is not sent


def test_a_json_body_has_its_own_smaller_limit_and_an_image_the_whole_one() -> None:
    limited = BodyLimit(echo_length, limit=20, json_limit=8)
    json_body = [("Content-Type", "application/json; charset=utf-8"), ("Content-Length", "12")]
    refused = anyio.run(call, limited, "POST", "/", [b"{" + b" " * 10 + b"}"], json_body)
    assert refused.status == 413 and refused.chunks_read == 0
    message = refused.json()["error"]["message"]
    assert message.startswith("a JSON body is 12 bytes; the limit is 8") and "yaml and image" in message
    streamed = anyio.run(call, limited, "POST", "/", [b"[1,", b"2,3", b",4]"], [("Content-Type", "application/json")])
    assert streamed.status == 413 and "a JSON body is over the limit of 8 bytes" in streamed.json()["error"]["message"]
    image = anyio.run(call, limited, "POST", "/", [b"x" * 12], [("Content-Type", "image/png"), ("Content-Length", "12")])
    assert image.status == 200 and image.json() == {"length": 12}


def test_an_app_that_fails_on_the_cut_body_still_answers_413() -> None:
    async def failing(scope: Scope, receive: Receive, send: Send) -> None:
        await Request(scope, receive).body()

    answer = anyio.run(call, BodyLimit(failing, limit=4), "POST", "/", [b"abc", b"def"])
    assert answer.status == 413


def test_the_api_key_is_a_bearer_token_or_a_subprotocol_never_a_query_parameter() -> None:
    key = SecretStr("s3cret")
    assert authorised(key, {"authorization": "Bearer s3cret"})
    assert authorised(key, {}, ["facing.v1", key_protocol("s3cret")])
    assert not authorised(key, {"access_token": "s3cret"})  # not a header; the query is no longer asked
    assert not authorised(key, {"authorization": "Bearer nope"})
    assert not authorised(key, {}, ["facing.v1", key_protocol("nope")])
    assert not authorised(key, {})
    assert authorised(None, {})


def test_unrouted_requests_are_labelled_by_matching_again() -> None:
    async def endpoint(_: Request) -> PlainTextResponse:
        return PlainTextResponse("")

    routes = [Route("/docs", endpoint), Mount("/static", routes=[Route("/{path:path}", endpoint)])]

    def arrived(path: str) -> dict[str, object]:
        return {"type": "http", "method": "GET", "path": path, "root_path": "", "headers": [], "query_string": b""}

    assert route_label(routes, {"route": Route("/v1/frames", endpoint)}, arrived("/v1/frames")) == "/v1/frames"
    assert route_label(routes, {}, arrived("/docs")) == "/docs"
    assert route_label(routes, {}, arrived("/static/index.html")) == "/static/{path}"
    assert route_label(routes, {}, arrived("/nowhere")) == "unmatched"
