"""Every field of an uploaded map checked: any value in any field is stored (201/200) or refused with
a 422 that names the field, never a 500, and a map stored is one every plan can be made on. In
process, the real app and its real map store (the same over loopback: tests/integration/test_attacks_maps.py)."""

from __future__ import annotations

import io
import json
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import yaml
from fastapi import FastAPI
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from facing.service.config.settings import Settings
from facing.service.serving.http.app import create_app
from facing.service.serving.runtime import build_runtime

GOOD = {"resolution": 0.1, "origin": [-2.0, -2.0, 0.0], "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
PLAN = {"person": {"x": 0.0, "y": 0.0, "facing_yaw": 0.0}, "robot": {"x": -1.0, "y": 0.0}, "map_id": "upload"}


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    app: FastAPI = create_app(Settings())
    runtime = build_runtime(Settings())
    runtime.ready = True
    app.state.runtime = runtime  # what the lifespan builds, without a server around it
    yield TestClient(app, raise_server_exceptions=False)
    runtime.close()


def png(side: int = 40) -> bytes:
    out = io.BytesIO()
    Image.fromarray(np.full((side, side), 254, dtype=np.uint8)).save(out, format="PNG")
    return out.getvalue()


def put_files(client: TestClient, meta: dict[str, Any], image: bytes | None = None) -> Any:
    files = {"yaml": ("map.yaml", yaml.safe_dump({"image": "map.png", **meta}).encode()), "image": ("map.png", image or png())}
    return client.put("/v1/maps/upload", files=files)


def assert_refused(response: Any, field: str) -> None:
    assert response.status_code == 422, response.text
    assert response.json()["error"]["code"] == "invalid_parameter" and field in response.json()["error"]["message"], response.text


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("resolution", 0),
        ("resolution", -1),
        ("resolution", math.nan),
        ("resolution", math.inf),
        ("resolution", "abc"),
        ("origin", [math.inf, 0, 0]),
        ("origin", [0, 0]),
        ("origin", 5),
        ("origin", [0, "x", 0]),
        ("free_thresh", "abc"),
        ("free_thresh", -0.1),
        ("occupied_thresh", 1.5),
        ("free_thresh", 0.9),  # above occupied_thresh: map_server refuses it too
        ("negate", 2),
        ("negate", "yes"),
    ],
)
def test_a_bad_field_is_a_422_that_names_it(client: TestClient, field: str, value: object) -> None:
    assert_refused(put_files(client, {**GOOD, field: value}), field)
    assert client.get("/healthz").status_code == 200


@pytest.mark.parametrize(("field", "value"), [("resolution", 0.0), ("origin", [math.inf, 0.0, 0.0]), ("origin", [0.0, math.nan, 0.0])])
def test_a_bad_json_map_is_refused_before_it_is_stored(client: TestClient, field: str, value: object) -> None:
    body = {**GOOD, "width": 4, "height": 4, "data": [0] * 16, field: value}
    del body["negate"], body["occupied_thresh"], body["free_thresh"]
    response = client.put("/v1/maps/json-bad", content=json.dumps(body), headers={"Content-Type": "application/json"})
    assert response.status_code in (400, 422) and field in response.text, response.text
    assert client.get("/v1/maps/json-bad").status_code == 404


def test_an_image_over_the_cell_limit_is_refused(client: TestClient) -> None:
    response = put_files(client, GOOD, png(4097))
    assert response.status_code == 400 and "at most" in response.json()["error"]["message"], response.text


def test_a_good_map_is_stored_and_planned_on(client: TestClient) -> None:
    assert put_files(client, GOOD).status_code in (200, 201)
    assert client.post("/v1/plan", json=PLAN).status_code == 200


JSONABLE = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=8,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from(sorted(GOOD)), value=JSONABLE)
def test_any_value_in_any_field_is_stored_or_a_422_never_a_500(client: TestClient, field: str, value: object) -> None:
    response = put_files(client, {**GOOD, field: value})
    assert response.status_code in (200, 201, 422), response.text
    if response.status_code == 422:
        assert field in response.json()["error"]["message"]
    else:  # what was stored plans: the bug was a map stored 201 that then failed every plan with a 500
        planned = client.post("/v1/plan", json=PLAN)
        assert planned.status_code == 200, planned.text


def test_a_map_past_the_store_s_cells_is_a_507_and_the_stored_ones_stay() -> None:
    settings = Settings.model_validate({"planner": {"max_stored_cells": 40 * 40 + 30 * 30}})
    app: FastAPI = create_app(settings)
    runtime = build_runtime(settings)
    runtime.ready = True
    app.state.runtime = runtime
    try:
        small = TestClient(app, raise_server_exceptions=False)
        files = {"yaml": ("map.yaml", yaml.safe_dump({"image": "map.png", **GOOD}).encode()), "image": ("map.png", png(40))}
        assert small.put("/v1/maps/first", files=files).status_code == 201
        files["image"] = ("map.png", png(31))
        refused = small.put("/v1/maps/second", files=files)
        assert refused.status_code == 507 and refused.json()["error"]["code"] == "maps_full", refused.text
        assert "planner.max_stored_cells" in refused.json()["error"]["message"]
        assert [m["id"] for m in small.get("/v1/maps").json()] == ["first"]
        files["image"] = ("map.png", png(30))
        assert small.put("/v1/maps/second", files=files).status_code == 201
    finally:
        runtime.close()
