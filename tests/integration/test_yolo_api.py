"""A server that detects with a user's YOLO model (a tiny one built here), on loopback."""

from __future__ import annotations

import json
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from websockets.sync.client import connect

from tests.frames import encode
from tests.integration.conftest import running_server
from tests.yolo_model import build_tiny_yolo

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def yolo_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    path = build_tiny_yolo(
        tmp_path_factory.mktemp("yolo") / "tiny.onnx", [(320.0, 320.0, 60.0, 180.0, 0, 0.9), (100.0, 300.0, 120.0, 80.0, 2, 0.95)]
    )
    with running_server(["--detectors.default", "yolo", "--detectors.yolo.model-path", str(path)]) as url:
        yield url


def test_frames_are_detected_with_the_yolo_model(yolo_url: str) -> None:
    white = encode(np.full((480, 640, 3), 255, dtype=np.uint8), "PNG")
    response = httpx.post(f"{yolo_url}/v1/frames", content=white, headers={"Content-Type": "image/png"}, timeout=30)
    assert response.status_code == 200, response.text
    persons = response.json()["persons"]
    assert [p["box"] for p in persons] == [[290.0, 150.0, 60.0, 180.0]]
    assert 0.7 < persons[0]["score"] < 0.8


def test_streams_may_switch_between_yolo_and_hog(yolo_url: str) -> None:
    with connect(yolo_url.replace("http", "ws") + "/v1/stream") as ws:
        ws.send(json.dumps({"type": "config", "detector": "hog"}))
        assert json.loads(ws.recv(timeout=30))["detector"] == "hog"
        ws.send(json.dumps({"type": "config", "detector": "yolo"}))
        assert json.loads(ws.recv(timeout=30))["detector"] == "yolo"
