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


# Each route that reads a body, and media types it refuses: whatever the body holds, the answer is
# the 415 naming the header, never what parsing the body as that type made of it ("too many fields").
REFUSED_TYPES = {
    "/v1/frames": ["application/x-www-form-urlencoded", "text/plain", "application/json"],
    "/v1/crops": ["application/x-www-form-urlencoded", "image/jpeg", "application/json"],
    "/v1/maps/garbage": ["application/x-www-form-urlencoded", "image/png", "text/plain"],
}
CURL_HINTS = {
    "/v1/frames": "-H 'Content-Type: image/jpeg'",
    "/v1/crops": "-F images=@",
    "/v1/maps/garbage": "-H 'Content-Type: application/json'",
}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    route=st.sampled_from(sorted(REFUSED_TYPES)),
    data=st.data(),
    body=st.binary(min_size=1, max_size=4096) | st.just(b"a=1&" * 64) | st.builds(lambda: _small_jpeg()),
)
def test_a_body_of_a_refused_type_gets_415_whatever_it_holds(http: httpx.Client, route: str, data: st.DataObject, body: bytes) -> None:
    content_type = data.draw(st.sampled_from(REFUSED_TYPES[route]))
    method = http.put if route.startswith("/v1/maps/") else http.post
    response = method(route, content=body, headers={"Content-Type": content_type})
    assert response.status_code == 415, (route, content_type, response.text[:300])
    message = response.json()["error"]["message"]
    assert f"Content-Type {content_type} is not accepted" in message, message
    if content_type == "application/x-www-form-urlencoded":
        assert CURL_HINTS[route] in message, message
