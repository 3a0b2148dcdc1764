"""Hypothesis-made garbage against a real server: always a clear 4xx, never a crash."""

from __future__ import annotations

import json

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.frames import encode, frame_rgb
from tests.strategies import JSON_VALUES

pytestmark = pytest.mark.slow

content_types = st.sampled_from(
    ["image/jpeg", "image/png", "application/octet-stream", "text/plain", "multipart/form-data; boundary=x", ""]
)


def assert_clear_refusal(response: httpx.Response) -> None:
    assert 400 <= response.status_code < 500, (response.status_code, response.text[:300])
    error = response.json()["error"]
    assert isinstance(error["code"], str) and len(error["message"]) > 5


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(body=st.binary(max_size=2048), content_type=content_types)
def test_garbage_bodies_are_refused(http: httpx.Client, body: bytes, content_type: str) -> None:
    response = http.post("/v1/frames", content=body, headers={"Content-Type": content_type} if content_type else {})
    assert_clear_refusal(response)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(boxes=JSON_VALUES)
def test_garbage_boxes_are_refused_or_served(http: httpx.Client, boxes: object, video_path: object) -> None:
    jpeg = _small_jpeg()
    response = http.post("/v1/frames", params={"boxes": json.dumps(boxes)}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    if response.status_code == 200:  # a valid list of boxes by chance (for example [])
        assert isinstance(response.json()["persons"], list)
    else:
        assert_clear_refusal(response)


def test_the_server_still_serves_after_the_garbage(http: httpx.Client, video_path: object) -> None:
    response = http.post(
        "/v1/frames", params={"boxes": "[[10, 10, 20, 40]]"}, content=_small_jpeg(), headers={"Content-Type": "image/jpeg"}
    )
    assert response.status_code == 200 and len(response.json()["persons"]) == 1


_cache: dict[str, bytes] = {}


def _small_jpeg() -> bytes:
    if "jpeg" not in _cache:
        _cache["jpeg"] = encode(frame_rgb()[:120, :160])
    return _cache["jpeg"]
