"""A server that detects with the bundled MoveNet: keypoints in every answer, on loopback."""

from __future__ import annotations

import json

import httpx
import numpy as np
import pytest
from websockets.sync.client import connect

from facing.service.perception.detectors.movenet import KEYPOINT_NAMES
from tests.frames import encode, frame_rgb, gt_boxes, iou

pytestmark = pytest.mark.slow


def test_frames_come_back_with_keypoints_and_their_angle(movenet_server: str) -> None:
    response = httpx.post(f"{movenet_server}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=30)
    assert response.status_code == 200, response.text
    persons = response.json()["persons"]
    assert len(persons) >= 4
    overlap = iou(np.array([p["box"] for p in persons]), gt_boxes())
    assert (overlap.max(axis=1) >= 0.5).sum() >= 4
    for person in persons:
        assert list(person["keypoints"]) == list(KEYPOINT_NAMES)
        assert all(len(k) == 3 and 0 <= k[2] <= 1 for k in person["keypoints"].values())
        assert 0 <= person["orientation"]["keypoint_deg"] < 360
        assert sum(person["orientation"]["probabilities"]) == pytest.approx(1.0, abs=1e-4)
        assert 0 < person["score"] <= 1


def test_given_boxes_have_no_keypoints(movenet_server: str) -> None:
    jpeg = encode(frame_rgb())
    files = {"image": ("f.jpg", jpeg, "image/jpeg"), "boxes": (None, json.dumps(gt_boxes()[:2].tolist()))}
    response = httpx.post(f"{movenet_server}/v1/frames", files=files, timeout=30)
    assert response.status_code == 200, response.text
    assert [p["keypoints"] for p in response.json()["persons"]] == [None, None]


def test_a_stream_on_the_default_server_may_pick_movenet(server_url: str) -> None:
    with connect(server_url.replace("http", "ws") + "/v1/stream") as ws:
        ws.send(json.dumps({"type": "config", "detector": "movenet"}))
        assert json.loads(ws.recv(timeout=30))["detector"] == "movenet"


def test_a_stream_answers_with_keypoints(movenet_server: str) -> None:
    with connect(movenet_server.replace("http", "ws") + "/v1/stream", max_size=None) as ws:
        ws.send(encode(frame_rgb()))
        answer = json.loads(ws.recv(timeout=60))
        assert answer["type"] == "result", answer
        assert len(answer["persons"]) >= 4 and all(len(p["keypoints"]) == 17 for p in answer["persons"])
