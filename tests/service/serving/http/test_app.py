"""The app as built, without its lifespan (no model is loaded): the generated OpenAPI document,
and the answers that need no runtime."""

from __future__ import annotations

import json
import re
from typing import Any

import anyio
import pytest
from fastapi import FastAPI

from facing.service.config.settings import Settings
from facing.service.serving.http.app import create_app
from tests.service.serving.http.asgi import call


@pytest.fixture(scope="module")
def app() -> FastAPI:
    return create_app(Settings())


@pytest.fixture(scope="module")
def openapi(app: FastAPI) -> dict[str, Any]:
    return app.openapi()


def body_of(openapi: dict[str, Any], path: str, method: str) -> dict[str, Any]:
    body: dict[str, Any] = openapi["paths"][path][method]["requestBody"]
    return body


def test_json_bodies_are_documented_from_their_models(openapi: dict[str, Any]) -> None:
    for path in ("/v1/plan", "/v1/plan/image"):
        body = body_of(openapi, path, "post")
        assert body["required"] and body["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/PlanIn"}
    schemas = openapi["components"]["schemas"]
    assert {"PlanIn", "PersonPoseIn", "SightingIn", "RobotPoseIn", "MapIn"} <= set(schemas)
    assert set(schemas["PlanIn"]["required"]) == {"robot"}


def test_multipart_bodies_are_documented_from_their_parameters(openapi: dict[str, Any]) -> None:
    schemas = openapi["components"]["schemas"]

    def form(path: str, method: str) -> dict[str, Any]:
        ref = body_of(openapi, path, method)["content"]["multipart/form-data"]["schema"]["$ref"]
        schema: dict[str, Any] = schemas[ref.rsplit("/", 1)[1]]
        return schema

    assert form("/v1/crops", "post")["required"] == ["images"]
    assert set(form("/v1/frames", "post")["properties"]) == {"image", "boxes"}
    assert set(form("/v1/maps/{map_id}", "put")["properties"]) == {"yaml", "image"}


def test_the_raw_image_and_the_json_map_are_the_only_bodies_written_by_hand(openapi: dict[str, Any]) -> None:
    frames = body_of(openapi, "/v1/frames", "post")
    assert frames["required"] and set(frames["content"]) == {"multipart/form-data", "image/jpeg", "image/png"}
    maps = body_of(openapi, "/v1/maps/{map_id}", "put")
    assert set(maps["content"]) == {"multipart/form-data", "application/json"}
    assert maps["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/MapIn"}
    assert set(openapi["components"]["schemas"]["MapIn"]["required"]) == {"resolution", "width", "height", "data"}


def test_every_reference_in_the_schema_names_a_component(openapi: dict[str, Any]) -> None:
    """The bodies the routes validate themselves (http/bodies.py) reference components, as FastAPI's own do."""
    text = json.dumps(openapi)
    names = set(re.findall(r'"#/components/schemas/([^"]+)"', text))
    assert names and names <= set(openapi["components"]["schemas"]), names - set(openapi["components"]["schemas"])


def test_every_route_is_documented(openapi: dict[str, Any]) -> None:
    assert set(openapi["paths"]) == {
        "/healthz",
        "/readyz",
        "/v1/model",
        "/metrics",
        "/v1/frames",
        "/v1/crops",
        "/v1/plan",
        "/v1/plan/image",
        "/v1/maps",
        "/v1/maps/{map_id}",
        "/v1/maps/{map_id}/image",
        "/v1/stream/schema",
    }
    assert "docs/stream-protocol.md" in openapi["paths"]["/v1/stream/schema"]["get"]["summary"]


def test_before_the_lifespan_the_server_is_not_ready(app: FastAPI) -> None:
    ready = anyio.run(call, app, "GET", "/readyz")
    assert ready.status == 503 and ready.json()["error"]["code"] == "not_ready"
    assert anyio.run(call, app, "GET", "/healthz").status == 200


def test_the_stream_schema_is_served(app: FastAPI) -> None:
    answer = anyio.run(call, app, "GET", "/v1/stream/schema")
    assert answer.status == 200 and isinstance(answer.json(), dict)


def test_a_declared_body_over_the_limit_is_refused_and_counted_under_its_route(app: FastAPI) -> None:
    big = str(Settings().limits.max_request_bytes + 1)
    answer = anyio.run(call, app, "POST", "/v1/plan", [b"{}"], [("Content-Length", big), ("Content-Type", "application/json")])
    assert answer.status == 413 and answer.json()["error"]["code"] == "payload_too_large"
    metrics = anyio.run(call, app, "GET", "/metrics").body.decode()
    assert 'facing_requests_total{route="/v1/plan",status="413"} 1.0' in metrics


def test_a_form_fastapi_cannot_parse_is_an_invalid_request(app: FastAPI) -> None:
    answer = anyio.run(call, app, "POST", "/v1/crops", [b"garbage"], [("Content-Type", "multipart/form-data")])  # no boundary
    assert answer.status == 400
    assert answer.json()["error"] == {
        "code": "invalid_request",
        "message": "the multipart body cannot be parsed: Missing boundary in multipart.",
    }
