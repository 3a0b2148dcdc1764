"""Every kind of refusal, with its status and code, in process and fast: the real app and the real
networks, one request each, no server. (The same over loopback, against real servers:
tests/integration/test_frames_api.py.)"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Iterator

import anyio
import httpx
import pytest
from fastapi import FastAPI

from facing.service.config.settings import Settings
from facing.service.serving.http.app import create_app
from facing.service.serving.runtime import build_runtime
from tests.frames import encode, frame_rgb
from tests.service.serving.http.asgi import Answer, call


@pytest.fixture(scope="module")
def app() -> Iterator[FastAPI]:
    settings = Settings()
    made = create_app(settings)
    runtime = build_runtime(settings)
    runtime.ready = True
    made.state.runtime = runtime  # what the lifespan builds, without a server around it
    yield made
    runtime.close()


def post(app: FastAPI, path: str, body: bytes, content_type: str, query: str = "") -> Answer:
    return anyio.run(call, app, "POST", path, [body], [("Content-Type", content_type)], query)


def form(path: str, **files: list[tuple[str, bytes, str]]) -> tuple[bytes, str]:
    """A multipart body as a client library makes it, and its Content-Type."""
    request = httpx.Request("POST", f"http://testserver{path}", files=[(field, part) for field, parts in files.items() for part in parts])
    return request.read(), request.headers["Content-Type"]


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_header(width: int, height: int) -> bytes:
    """A well-formed PNG of a few dozen bytes whose header says ``width`` × ``height``."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", zlib.compress(b"")) + png_chunk(b"IEND", b"")


def refusal(answer: Answer) -> tuple[int, str]:
    body = answer.json()
    assert set(body) == {"error"} and len(body["error"]["message"]) > 10, body
    return answer.status, str(body["error"]["code"])


JPEG = encode(frame_rgb()[:240, :320])


@pytest.mark.parametrize(
    ("body", "content_type", "query", "expected"),
    [
        (JPEG, "text/plain", "", (415, "unsupported_media_type")),
        (b"", "image/jpeg", "", (400, "empty_body")),
        (JPEG[: len(JPEG) // 3], "image/jpeg", "", (400, "invalid_image")),
        (b"GIF89a and more", "image/jpeg", "", (415, "unsupported_media_type")),
        (png_header(100_000, 100_000), "image/png", "", (413, "image_too_large")),
        (JPEG, "image/jpeg", "boxes=[[1,2,3]]", (422, "invalid_boxes")),
        (JPEG, "image/jpeg", "boxes=[[5000,5000,20,40]]", (422, "invalid_boxes")),
        (JPEG, "image/jpeg", "budget_ms=abc", (422, "invalid_parameter")),
        (JPEG, "image/jpeg", "budget_ms=0", (422, "invalid_parameter")),
        (JPEG, "image/jpeg", 'camera={"fx":1}', (422, "invalid_parameter")),
        (JPEG, "image/jpeg", 'robot={"x":"left"}', (422, "invalid_parameter")),
        (JPEG, "image/jpeg", "map_id=nowhere", (404, "not_found")),
    ],
    ids=[
        "not-an-image-type",
        "empty",
        "truncated",
        "a-gif",
        "too-many-pixels",
        "box-of-three",
        "box-outside",
        "budget-not-a-number",
        "budget-zero",
        "camera-not-a-camera",
        "robot-not-a-pose",
        "map-not-stored",
    ],
)
def test_each_bad_frame_gets_its_status_and_code(
    app: FastAPI, body: bytes, content_type: str, query: str, expected: tuple[int, str]
) -> None:
    assert refusal(post(app, "/v1/frames", body, content_type, query)) == expected


def test_a_good_frame_is_answered_between_the_refusals(app: FastAPI) -> None:
    answer = post(app, "/v1/frames", JPEG, "image/jpeg", "boxes=[[10,10,40,100]]")
    assert answer.status == 200 and len(answer.json()["persons"]) == 1


def test_an_unknown_query_parameter_is_refused_naming_it_and_the_ones_the_route_reads(app: FastAPI) -> None:
    """A misspelt ``boxs`` once ran the detector on the whole frame as though nothing were given."""
    status, code = refusal(answer := post(app, "/v1/frames", JPEG, "image/jpeg", "boxs=[[10,10,40,100]]"))
    assert (status, code) == (422, "invalid_parameter")
    message = answer.json()["error"]["message"]
    assert "'boxs'" in message and "POST /v1/frames takes boxes, budget_ms, camera, map_id, robot" in message
    assert refusal(anyio.run(call, app, "GET", "/v1/model", [b""], [], "verbose=1")) == (422, "invalid_parameter")
    assert anyio.run(call, app, "GET", "/v1/model").status == 200  # without it, served


def test_a_bad_crop_among_good_ones_is_named(app: FastAPI) -> None:
    good = encode(frame_rgb()[180:260, 370:400], "PNG")
    body, content_type = form(
        "/v1/crops", images=[("a.png", good, "image/png"), ("b.png", b"\x89PNG\r\n\x1a\nbroken", "image/png"), ("c.png", good, "image/png")]
    )
    answer = post(app, "/v1/crops", body, content_type)
    assert refusal(answer) == (400, "invalid_image")
    assert answer.json()["error"]["message"].startswith("images[1] (crop 2 of 3): ")
    body, content_type = form("/v1/crops", images=[("a.png", good, "image/png"), ("c.png", good, "image/png")])
    assert post(app, "/v1/crops", body, content_type).status == 200


def test_a_bad_map_id_is_an_invalid_parameter(app: FastAPI) -> None:
    answer = anyio.run(
        call,
        app,
        "PUT",
        "/v1/maps/not a map!",
        [json.dumps({"resolution": 1, "width": 1, "height": 1, "data": [0]}).encode()],
        [("Content-Type", "application/json")],
    )
    assert refusal(answer) == (422, "invalid_parameter")
