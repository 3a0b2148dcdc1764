"""POST /v1/frames against a real uvicorn server on loopback, with real vtest.avi frames."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import httpx
import numpy as np
import pytest

from facing.core.onnx_sessions import usable_cores
from tests.frames import encode, frame_rgb, gt_boxes, iou

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def jpeg(video_path: object) -> bytes:
    return encode(frame_rgb())


def check_person(person: dict[str, object]) -> None:
    orientation = person["orientation"]
    assert isinstance(orientation, dict)
    assert orientation["class"] in range(8)
    assert orientation["class_centre_deg"] == 45 * orientation["class"]
    assert 0 <= orientation["continuous_deg"] < 360
    probabilities = orientation["probabilities"]
    assert len(probabilities) == 8 and abs(sum(probabilities) - 1) < 1e-3
    assert orientation["class"] == int(np.argmax(probabilities))
    assert orientation["confidence"] == pytest.approx(max(probabilities), abs=1e-6)  # calibrated: the largest is the confidence


def test_health_and_readiness(http: httpx.Client) -> None:
    assert http.get("/healthz").json() == {"status": "ok"}
    assert http.get("/readyz").json() == {"status": "ready"}


def test_a_frame_returns_the_walking_people(http: httpx.Client, jpeg: bytes) -> None:
    response = http.post("/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert response.status_code == 200, response.text
    body = response.json()
    assert (body["image"]["width"], body["image"]["height"]) == (768, 576)
    # No camera model: the frame's six people put the camera well above them (PETS's is 7 m up).
    view = body["image"]["view"]
    assert view["source"] == "estimated" and view["elevated"] and view["people"] >= 3 and view["camera_height_m"] > 2.5
    # The default route reads 3D landmarks for the tallest people, as the frame budget allows.
    assert set(body["timings_ms"]) == {"decode", "detect", "classify", "landmarks", "total"}
    persons = body["persons"]
    assert any("landmarks" in p["orientation"]["sources"] for p in persons)
    truth = gt_boxes()
    assert len(persons) >= len(truth) // 2
    for person in persons:
        check_person(person)
        assert isinstance(person["score"], float)
    # Most detections are real people: they match a ground-truth box at IoU ≥ 0.5.
    overlaps = iou(np.array([p["box"] for p in persons]), truth).max(axis=1)
    assert np.mean(overlaps >= 0.5) >= 0.6


def test_every_person_gets_landmarks_unless_a_budget_runs_out(http: httpx.Client, jpeg: bytes) -> None:
    truth = gt_boxes()
    params = {"boxes": json.dumps(truth.tolist())}

    def read(**extra: str) -> list[bool]:
        response = http.post("/v1/frames", params={**params, **extra}, content=jpeg, headers={"Content-Type": "image/jpeg"})
        assert response.status_code == 200, response.text
        return ["landmarks" in p["orientation"]["sources"] for p in response.json()["persons"]]

    assert all(read())  # no budget: all of them, whatever the machine's load
    assert all(read(budget_ms="60000"))
    # A budget spent before the pass begins reads the tallest person alone; the rest keep the net's answer.
    tight = read(budget_ms="0.001")
    assert tight == [i == int(np.argmax(truth[:, 3])) for i in range(len(truth))]
    for bad in ("0", "-5", "soon", "1e9"):
        response = http.post("/v1/frames", params={**params, "budget_ms": bad}, content=jpeg, headers={"Content-Type": "image/jpeg"})
        assert response.status_code == 422 and "budget_ms" in response.json()["error"]["message"], response.text


def test_given_boxes_are_classified_in_order(http: httpx.Client, jpeg: bytes) -> None:
    truth = gt_boxes()[::-1]  # any order is kept
    response = http.post("/v1/frames", params={"boxes": json.dumps(truth.tolist())}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert response.status_code == 200, response.text
    persons = response.json()["persons"]
    assert len(persons) == len(truth)
    for person, box in zip(persons, truth):
        np.testing.assert_allclose(person["box"], box, atol=0.01)
        assert person["score"] is None
        check_person(person)
    assert response.json()["timings_ms"]["detect"] == 0.0


def test_multipart_with_boxes_field_matches_the_raw_body(http: httpx.Client, jpeg: bytes) -> None:
    truth = gt_boxes()[:3]
    raw = http.post("/v1/frames", params={"boxes": json.dumps(truth.tolist())}, content=jpeg, headers={"Content-Type": "image/jpeg"}).json()
    multipart = http.post("/v1/frames", files={"image": ("frame.jpg", jpeg, "image/jpeg")}, data={"boxes": json.dumps(truth.tolist())})
    assert multipart.status_code == 200, multipart.text
    assert [p["orientation"] for p in multipart.json()["persons"]] == [p["orientation"] for p in raw["persons"]]


def test_multipart_without_boxes_detects(http: httpx.Client, jpeg: bytes) -> None:
    response = http.post("/v1/frames", files={"image": ("frame.jpg", jpeg, "image/jpeg")})
    assert response.status_code == 200 and len(response.json()["persons"]) > 0


def test_png_frames_work_too(http: httpx.Client) -> None:
    png = encode(frame_rgb(), "PNG")
    response = http.post("/v1/frames", params={"boxes": "[[377, 180, 26, 79]]"}, content=png, headers={"Content-Type": "image/png"})
    assert response.status_code == 200 and len(response.json()["persons"]) == 1


def test_an_empty_box_list_returns_no_persons(http: httpx.Client, jpeg: bytes) -> None:
    response = http.post("/v1/frames", params={"boxes": "[]"}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert response.status_code == 200 and response.json()["persons"] == []


def bad_requests(jpeg: bytes) -> list[tuple[str, dict[str, object], int, str]]:
    big_png = encode(np.zeros((5000, 5000), dtype=np.uint8), "PNG")  # 25 Mpx in ~25 kB
    return [
        ("not an image", {"content": b"hello", "headers": {"Content-Type": "image/jpeg"}}, 415, "unsupported_media_type"),
        ("empty", {"content": b"", "headers": {"Content-Type": "image/jpeg"}}, 400, "empty_body"),
        ("truncated", {"content": jpeg[: len(jpeg) // 3], "headers": {"Content-Type": "image/jpeg"}}, 400, "invalid_image"),
        ("wrong type", {"content": jpeg, "headers": {"Content-Type": "text/plain"}}, 415, "unsupported_media_type"),
        ("too many bytes", {"content": jpeg * 200, "headers": {"Content-Type": "image/jpeg"}}, 413, "payload_too_large"),
        ("bomb", {"content": big_png, "headers": {"Content-Type": "image/png"}}, 413, "image_too_large"),
        (
            "boxes not json",
            {"content": jpeg, "params": {"boxes": "[[1,2"}, "headers": {"Content-Type": "image/jpeg"}},
            422,
            "invalid_boxes",
        ),
        (
            "box outside",
            {"content": jpeg, "params": {"boxes": "[[900, 10, 20, 40]]"}, "headers": {"Content-Type": "image/jpeg"}},
            422,
            "invalid_boxes",
        ),
        (
            "box of three",
            {"content": jpeg, "params": {"boxes": "[[1, 2, 3]]"}, "headers": {"Content-Type": "image/jpeg"}},
            422,
            "invalid_boxes",
        ),
        ("no image field", {"files": {"picture": ("f.jpg", jpeg, "image/jpeg")}}, 400, "invalid_request"),
        (
            "broken multipart",
            {"content": b"--xx\r\ngarbage", "headers": {"Content-Type": "multipart/form-data; boundary=xx"}},
            400,
            "invalid_request",
        ),
    ]


def test_bad_input_gets_a_clear_4xx_and_the_server_keeps_serving(http: httpx.Client, jpeg: bytes) -> None:
    for name, kwargs, status, code in bad_requests(jpeg):
        response = http.post("/v1/frames", **kwargs)  # type: ignore[arg-type]
        assert response.status_code == status, (name, response.status_code, response.text)
        error = response.json()["error"]
        assert error["code"] == code, name
        assert len(error["message"]) > 10, name
        # The next good request still works.
        good = http.post("/v1/frames", params={"boxes": "[[377, 180, 26, 79]]"}, content=jpeg, headers={"Content-Type": "image/jpeg"})
        assert good.status_code == 200, name


def test_curl_without_a_content_type_is_told_which_header_to_send(server_url: str, jpeg: bytes, tmp_path: Path) -> None:
    """``curl --data-binary @frame.jpg`` labels the JPEG a form: the answer names the header, not the form's faults."""
    (tmp_path / "frame.jpg").write_bytes(jpeg)
    done = subprocess.run(
        ["curl", "-s", "-w", "\n%{http_code}", "--data-binary", "@frame.jpg", f"{server_url}/v1/frames"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    body, status = done.stdout.rsplit("\n", 1)
    assert status == "415", body
    message = json.loads(body)["error"]["message"]
    assert "application/x-www-form-urlencoded" in message and "-H 'Content-Type: image/jpeg'" in message, message


def test_unknown_routes_and_methods_get_json_errors(http: httpx.Client) -> None:
    missing = http.get("/v1/nothing")
    assert missing.status_code == 404 and missing.json()["error"]["code"] == "http_error"
    wrong = http.get("/v1/frames")
    assert wrong.status_code == 405 and "error" in wrong.json()


def test_model_endpoint_describes_the_bundled_model(http: httpx.Client) -> None:
    body = http.get("/v1/model").json()
    serving = body["serving"]
    assert serving == {
        "preset": None,
        "detector": "centernet",
        "detectors": serving["detectors"],
        "landmark_people": 32,
        "networks": serving["networks"],
        "onnx_threads": {"alone": usable_cores(), "busy": 1},  # a thread a core for a call alone (issue 27)
        "head": None,  # the learned head is off unless asked for (docs/training.md)
    }
    assert {"hog", "centernet", "movenet"} <= set(serving["detectors"])
    # Where each network runs (issue 27): the CPU build here, OpenCV for the classical detectors.
    assert serving["networks"] == {
        "orientation": "cpu",
        "landmarks": "cpu",
        **{f"detector.{name}": "cpu" for name in ("centernet", "movenet")},
    } | {f"detector.{name}": "opencv" for name in ("hog", "haar")}
    assert body["config"]["input_size"] == 32
    assert 0 < body["metrics"]["val"]["top1"] <= 1
    assert body["data"]["val_persons"] == [3, 11, 19]


def test_openapi_schema_is_served(http: httpx.Client) -> None:
    schema = http.get("/openapi.json").json()
    assert "/v1/frames" in schema["paths"]
    assert "image/jpeg" in schema["paths"]["/v1/frames"]["post"]["requestBody"]["content"]


def test_the_container_healthcheck_reports_readiness(server_url: str) -> None:
    import os
    import subprocess
    import sys

    port = server_url.rsplit(":", 1)[1]
    ready = subprocess.run(
        [sys.executable, "-m", "facing.service.healthcheck"], env={**os.environ, "FACING_SERVER__PORT": port}, timeout=30
    )
    assert ready.returncode == 0
    from tests.integration.conftest import free_port

    down = subprocess.run(
        [sys.executable, "-m", "facing.service.healthcheck"], env={**os.environ, "FACING_SERVER__PORT": str(free_port())}, timeout=30
    )
    assert down.returncode == 1


def test_goals_come_with_a_camera_model_and_the_robot_pose(http: httpx.Client, jpeg: bytes) -> None:
    camera = json.dumps({"fx": 700.0, "fy": 700.0, "cx": 384.0, "cy": 288.0, "height_m": 6.0, "pitch_rad": 0.6})
    robot = json.dumps({"x": 0.0, "y": 0.0, "yaw": 0.0})
    response = http.post("/v1/frames", params={"camera": camera, "robot": robot}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert response.status_code == 200, response.text
    persons = [p for p in response.json()["persons"] if p["position"] is not None]
    assert persons
    for person in persons:
        goal, position = person["goal"], person["position"]
        # The goal stands within 2 m of the person, looking at them.
        assert ((goal["x"] - position["x"]) ** 2 + (goal["y"] - position["y"]) ** 2) ** 0.5 <= 2.0 + 0.01  # positions are rounded to mm
        look = np.arctan2(position["y"] - goal["y"], position["x"] - goal["x"])
        assert abs(np.angle(np.exp(1j * (look - goal["yaw"])))) < 0.01
        assert goal["orientation_confidence"] == person["orientation"]["confidence"]
        # The second look (for everyone: planner.second_look_below is 1 by default) keeps the robot's
        # range from the person (the robot is at the origin).
        second = person["second_look"]
        assert np.hypot(second["x"] - position["x"], second["y"] - position["y"]) == pytest.approx(position["range_m"], abs=0.01)
    bad = http.post("/v1/frames", params={"robot": "{]"}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid_parameter" and "robot" in bad.json()["error"]["message"]
    missing = http.post("/v1/frames", params={"robot": robot, "map_id": "nowhere"}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert missing.status_code == 404
