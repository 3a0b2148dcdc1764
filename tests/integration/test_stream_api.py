"""WS /v1/stream, POST /v1/crops, /metrics and the API key against real servers on loopback."""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Iterator

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from facing.service.config.settings import Settings
from tests.frames import encode, frame_rgb, gt_boxes
from tests.geometry import angle_between, foot_on_floor, in_map
from tests.integration.conftest import start_server, stop, wait_ready

pytestmark = pytest.mark.slow


def ws_url(http_url: str) -> str:
    return http_url.replace("http://", "ws://") + "/v1/stream"


def frames(video_path: object, count: int) -> list[bytes]:
    return [encode(frame_rgb(100 + i)) for i in range(count)]


def receive_json(ws: object, timeout: float = 30.0) -> dict[str, object]:
    return dict(json.loads(ws.recv(timeout=timeout)))  # type: ignore[attr-defined]


def test_a_stream_answers_frames_in_order_with_tracks(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        answers = []
        for i, jpeg in enumerate(frames(video_path, 4)):
            time.sleep(0.04)  # under the 30 frames per second limit
            ws.send(json.dumps({"type": "frame", "frame_id": 1000 + i, "timestamp": i / 7}))
            ws.send(jpeg)
            answers.append(receive_json(ws))  # one at a time: nothing is dropped
    assert [a["frame_id"] for a in answers] == [1000, 1001, 1002, 1003]
    assert answers[-1]["dropped"] == 0 and answers[-1]["processed"] == 4 and answers[-1]["received"] == 4
    for answer in answers:
        assert answer["type"] == "result" and isinstance(answer["age_ms"], float)
        for person in answer["persons"]:  # type: ignore[attr-defined]
            assert isinstance(person["track_id"], int) and 0 <= person["smoothed"]["continuous_deg"] < 360
            assert 0 <= person["fused"]["continuous_deg"] < 360 and person["fused"]["class"] in range(8)
            assert person["walking"] is None or person["walking"]["speed_unit"] == "heights/s"
            assert person["orientation"]["class"] in range(8)
    # A walking person keeps a track id over consecutive frames.
    ids = [{p["track_id"] for p in a["persons"]} for a in answers]  # type: ignore[attr-defined]
    assert ids[0] & ids[-1]


@pytest.fixture(scope="module")
def unlimited_server() -> Iterator[str]:
    """A server whose rate limit lets a burst of frames through, so that what drops them is the one waiting slot alone."""
    process, url = start_server(["--stream.max-burst", "100", "--stream.max-fps", "1000"])
    try:
        wait_ready(process, url)
        yield url
    finally:
        stop(process)


def test_frames_sent_faster_than_processed_are_dropped_latest_wins(unlimited_server: str, video_path: object) -> None:
    burst = frames(video_path, 2) * 6
    with connect(ws_url(unlimited_server), max_size=None) as ws:
        # Twelve frames sent back to back arrive within a millisecond or two on loopback; decoding and
        # detecting one takes longer than that on any machine, so while the first is processed the
        # others replace each other in the one waiting slot.
        for jpeg in burst:
            ws.send(jpeg)
        answers = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            answers.append(receive_json(ws))
            if answers[-1]["processed"] + answers[-1]["dropped"] == 12:  # type: ignore[operator]
                break
    last = answers[-1]
    assert last["received"] == 12 and last["dropped"] >= 6 and last["rate_limited"] == 0
    assert answers[-1]["frame_id"] == 11  # the newest frame is always processed
    assert [a["frame_id"] for a in answers] == sorted(a["frame_id"] for a in answers)  # type: ignore[type-var]


def test_the_two_stages_answer_frames_and_failures_in_the_order_they_came(unlimited_server: str, video_path: object) -> None:
    """Frames a little faster than a frame's whole cost, a broken one among them: the next frame is
    detected while the one before finishes, yet every answer, the broken frame's error too, comes
    in the order the frames were sent."""
    good = frames(video_path, 3)
    sent = [*good, b"not an image at all", *good]
    with connect(ws_url(unlimited_server), max_size=None) as ws:
        for i, data in enumerate(sent):
            ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / 15}))
            ws.send(data)
            time.sleep(0.06 if i != 3 else 0.3)  # the broken frame waits long enough to be taken, not replaced
        messages = []
        while not messages or messages[-1].get("frame_id") != len(sent) - 1:
            messages.append(receive_json(ws))
    ids = [m["frame_id"] for m in messages]
    assert ids == sorted(ids) and len(set(ids)) == len(ids)  # type: ignore[type-var]
    broken = [m for m in messages if m["type"] == "error"]
    assert [m["frame_id"] for m in broken] == [3] and broken[0]["error"]["code"] == "unsupported_media_type"  # type: ignore[index]
    assert messages[-1]["type"] == "result" and messages[-1]["processed"] + messages[-1]["dropped"] <= len(sent)


def test_frames_over_the_rate_limit_are_dropped_and_counted(server_url: str, video_path: object) -> None:
    jpeg = frames(video_path, 1)[0]
    burst = Settings().stream.max_burst
    with connect(ws_url(server_url), max_size=None) as ws:
        for _ in range(burst + 5):  # at once: the bucket's burst goes through, the rest far above 30 per second
            ws.send(jpeg)
        messages = [receive_json(ws)]
        while messages[-1]["type"] != "result":
            messages.append(receive_json(ws))
    refusals = [m for m in messages if m["type"] == "error"]
    assert len(refusals) >= 3 and all(m["error"]["code"] == "rate_limited" for m in refusals)  # type: ignore[index]
    assert messages[-1]["rate_limited"] == len(refusals) and messages[-1]["frame_id"] in range(burst)


def test_bad_messages_get_errors_and_the_stream_goes_on(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        for text in ("not json", "[1, 2]", json.dumps({"type": "dance"}), json.dumps({"type": "frame", "frame_id": "x"})):
            ws.send(text)
            answer = receive_json(ws)
            assert answer["type"] == "error" and answer["error"]["code"] == "invalid_control"  # type: ignore[index]
        ws.send(b"garbage, not an image")
        answer = receive_json(ws)
        assert answer["type"] == "error" and answer["error"]["code"] == "unsupported_media_type"  # type: ignore[index]
        ws.send(json.dumps({"type": "config", "budget_ms": 80}))
        assert receive_json(ws) == {
            "type": "config",
            "budget_ms": 80.0,
            "detector": "centernet",
            "detect_every": "auto",
            "camera": None,
            "walking_fusion": True,
            "robot": None,
            "map_id": None,
        }
        ws.send(json.dumps({"type": "config", "map_id": "nowhere"}))
        assert "no stored map" in receive_json(ws)["error"]["message"]  # type: ignore[index]
        ws.send(json.dumps({"type": "config", "robot": {"x": "left"}}))
        assert receive_json(ws)["type"] == "error"
        ws.send(json.dumps({"type": "frame", "robot": {"x": 1.0}}))
        assert receive_json(ws)["type"] == "error"
        ws.send(json.dumps({"type": "config", "walking_fusion": "yes"}))
        assert receive_json(ws)["type"] == "error"
        ws.send(json.dumps({"type": "config", "walking_fusion": False}))
        assert receive_json(ws)["walking_fusion"] is False
        ws.send(json.dumps({"type": "config", "detect_every": 0}))
        assert receive_json(ws)["type"] == "error"
        ws.send(json.dumps({"type": "config", "detector": "yolo"}))
        assert receive_json(ws)["type"] == "error"
        ws.send(json.dumps({"type": "config", "camera": {"fx": -1}}))
        assert receive_json(ws)["type"] == "error"
        time.sleep(0.05)  # keep under the frame-rate limit
        ws.send(frames(video_path, 1)[0])
        answer = receive_json(ws)
        assert answer["type"] == "result" and answer["budget_ms"] == 80.0


def test_crops_are_classified_in_order(http: httpx.Client, video_path: object) -> None:
    image = frame_rgb()
    crops = []
    for x, y, w, h in gt_boxes()[:3].astype(int):
        crops.append(("images", (f"{x}.png", encode(image[y : y + h, x : x + w], "PNG"), "image/png")))
    response = http.post("/v1/crops", files=crops)
    assert response.status_code == 200, response.text
    body = response.json()
    assert len(body["crops"]) == 3 and all(c["class"] in range(8) for c in body["crops"])
    # Each answer belongs to its crop: the same crops in reverse order get the same answers reversed.
    reversed_body = http.post("/v1/crops", files=crops[::-1]).json()
    for answer, original in zip(reversed_body["crops"], body["crops"][::-1]):
        assert answer["probabilities"] == pytest.approx(original["probabilities"], abs=1e-5)
    assert len({c["continuous_deg"] for c in body["crops"]}) == 3
    refused = http.post("/v1/crops", files=[("pictures", ("a.png", b"x", "image/png"))])
    assert refused.status_code == 400 and refused.json()["error"]["code"] == "invalid_request"
    bad = http.post("/v1/crops", files=[("images", ("a.png", b"not a png", "image/png"))])
    assert bad.status_code == 415


def test_metrics_count_requests_and_frames(http: httpx.Client) -> None:
    text = http.get("/metrics").text
    assert "facing_requests_total" in text and "facing_stage_seconds_bucket" in text
    assert 'facing_frames_total{outcome="received"}' in text and "facing_model_info" in text


def test_an_api_key_guards_everything_but_health(guarded_server: str) -> None:
    assert httpx.get(f"{guarded_server}/healthz").status_code == 200
    assert httpx.get(f"{guarded_server}/readyz").status_code == 200
    refused = httpx.get(f"{guarded_server}/v1/model")
    assert refused.status_code == 401 and refused.json()["error"]["code"] == "unauthorized"
    assert httpx.get(f"{guarded_server}/v1/model", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert httpx.get(f"{guarded_server}/v1/model", headers={"Authorization": "Bearer s3cret"}).status_code == 200
    with connect(ws_url(guarded_server)) as ws, pytest.raises(ConnectionClosed) as info:
        ws.recv(timeout=10)
    assert info.value.rcvd is not None and info.value.rcvd.code == 1008


def test_streams_beyond_the_limit_are_refused_cleanly(guarded_server: str) -> None:
    url, key = ws_url(guarded_server), {"Authorization": "Bearer s3cret"}
    with connect(url, additional_headers=key) as first:
        first.send(json.dumps({"type": "config"}))
        assert receive_json(first)["type"] == "config"
        with connect(url, additional_headers=key) as second, pytest.raises(ConnectionClosed) as info:
            second.recv(timeout=10)
        assert info.value.rcvd is not None and info.value.rcvd.code == 1013
    # Once the first stream is gone, a new one is served.
    with connect(url, additional_headers=key) as third:
        third.send(json.dumps({"type": "config"}))
        assert receive_json(third)["type"] == "config"


def test_abrupt_disconnects_leave_the_server_serving(server_url: str, video_path: object) -> None:
    jpeg = frames(video_path, 1)[0]
    for _ in range(3):
        with contextlib.suppress(OSError, ConnectionClosed), connect(ws_url(server_url), max_size=None) as ws:
            ws.send(jpeg)
            ws.socket.close()  # no closing handshake, mid-processing
    time.sleep(1.0)
    with connect(ws_url(server_url), max_size=None) as ws:
        ws.send(jpeg)
        assert receive_json(ws)["type"] == "result"
    # Every stream is gone once the server has seen the closes (it notices each within moments).
    deadline = time.monotonic() + 10
    while "facing_active_streams 0.0" not in (metrics := httpx.get(f"{server_url}/metrics").text) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert "facing_active_streams 0.0" in metrics


CAMERA = {"fx": 800.0, "fy": 800.0, "cx": 384.0, "cy": 288.0, "height_m": 7.0, "pitch_rad": 0.6}


def test_a_camera_model_gives_floor_positions(http: httpx.Client, video_path: object) -> None:
    jpeg = encode(frame_rgb())
    boxes = json.dumps(gt_boxes()[:2].tolist())
    plain = http.post("/v1/frames", params={"boxes": boxes}, content=jpeg, headers={"Content-Type": "image/jpeg"}).json()
    assert all(p["position"] is None for p in plain["persons"])
    located = http.post(
        "/v1/frames", params={"boxes": boxes, "camera": json.dumps(CAMERA)}, content=jpeg, headers={"Content-Type": "image/jpeg"}
    )
    assert located.status_code == 200, located.text
    for person in located.json()["persons"]:
        position = person["position"]
        x, y = foot_on_floor(CAMERA, person["box"])  # type: ignore[misc]
        assert position["frame_id"] == "base_link"
        assert (position["x"], position["y"], position["range_m"]) == pytest.approx((x, y, math.hypot(x, y)), abs=2e-3)
        # docs/orientation.md: the facing yaw is the bearing from the person to the camera plus θ.
        facing = math.atan2(-y, -x) + math.radians(person["orientation"]["continuous_deg"])
        assert angle_between(position["facing_yaw"], facing) < 1e-3
    bad = http.post("/v1/frames", params={"camera": '{"fx": 1}'}, content=jpeg, headers={"Content-Type": "image/jpeg"})
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid_parameter" and "camera" in bad.json()["error"]["message"]


def test_a_stream_with_a_camera_model_gives_floor_positions(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        ws.send(json.dumps({"type": "config", "camera": CAMERA}))
        assert receive_json(ws)["camera"]["height_m"] == 7.0  # type: ignore[index]
        ws.send(frames(video_path, 1)[0])
        answer = receive_json(ws)
    assert answer["persons"]
    for person in answer["persons"]:  # type: ignore[attr-defined]
        x, y = foot_on_floor(CAMERA, person["box"])  # type: ignore[misc]
        assert (person["position"]["x"], person["position"]["y"]) == pytest.approx((x, y), abs=2e-3)


def test_a_stream_can_switch_to_the_haar_detector(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        ws.send(json.dumps({"type": "config", "detector": "haar"}))
        assert receive_json(ws)["detector"] == "haar"
        ws.send(frames(video_path, 1)[0])
        answer = receive_json(ws)
    assert answer["type"] == "result" and answer["timings_ms"]["detect"] > 0  # type: ignore[index]


def test_detection_every_n_frames_classifies_tracks_in_between(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        ws.send(json.dumps({"type": "config", "detect_every": 3}))
        assert receive_json(ws)["detect_every"] == 3
        answers = []
        for i, jpeg in enumerate(frames(video_path, 5)):
            time.sleep(0.04)  # under the 30 frames per second limit
            ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / 7}))
            ws.send(jpeg)
            answers.append(receive_json(ws))
    assert [a["detected"] for a in answers] == [True, False, False, True, False]
    between = answers[1]
    assert between["timings_ms"]["detect"] == 0.0  # type: ignore[index]
    # The frames between detections keep the tracks: same ids as the detected frame.
    assert {p["track_id"] for p in between["persons"]} == {p["track_id"] for p in answers[0]["persons"]}  # type: ignore[attr-defined]


def test_json_logs_are_one_object_per_line_with_request_fields(tmp_path: object) -> None:
    from pathlib import Path

    log_path = Path(str(tmp_path)) / "server.log"
    process, url = start_server([], env={"FACING_SERVER__LOG_FORMAT": "json"}, log_path=log_path)
    try:
        wait_ready(process, url)
        httpx.get(f"{url}/v1/model")
    finally:
        stop(process)
    entries = [json.loads(line) for line in log_path.read_text().splitlines() if line.strip()]
    request = next(e for e in entries if e.get("path") == "/v1/model")
    assert request["status"] == 200 and request["method"] == "GET" and request["duration_ms"] >= 0
    assert {"time", "level", "logger", "message"} <= set(request)
    assert any("shutdown complete" in e["message"] for e in entries)


def test_with_a_camera_and_the_robot_pose_every_located_person_gets_a_goal(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        ws.send(json.dumps({"type": "config", "camera": CAMERA, "robot": {"x": 1.0, "y": 2.0, "yaw": 0.5}}))
        assert receive_json(ws)["robot"] == {"x": 1.0, "y": 2.0, "yaw": 0.5}
        ws.send(frames(video_path, 1)[0])
        answer = receive_json(ws)
    located = [p for p in answer["persons"] if p["position"] is not None]  # type: ignore[attr-defined]
    assert located and all(p["goal"]["frame_id"] == "map" for p in located)
    assert all(p["goal"]["observed_class"] in (0, 1, 7) for p in located)  # open floor: a frontal view is always free
    robot = {"x": 1.0, "y": 2.0, "yaw": 0.5}
    for person in located:
        # The robot's pose puts the person in the map; the goal is a ring's radius from them there,
        # looking at them, on the side they face.
        px, py = in_map(robot, person["position"]["x"], person["position"]["y"])
        goal = person["goal"]
        assert math.hypot(goal["x"] - px, goal["y"] - py) == pytest.approx(goal["ring_m"], abs=2e-3)
        assert angle_between(goal["yaw"], math.atan2(py - goal["y"], px - goal["x"])) < 2e-3
        facing_in_map = person["position"]["facing_yaw"] + robot["yaw"]
        assert angle_between(math.atan2(goal["y"] - py, goal["x"] - px), facing_in_map) <= math.radians(67.5)


def test_a_tight_budget_detects_in_strips_and_keeps_the_tracks(server_url: str, video_path: object) -> None:
    with connect(ws_url(server_url), max_size=None) as ws:
        # HOG, whose cost follows the area it searches: a strip of the frame costs a share of it. A 1 ms
        # budget is less than half of what a whole frame costs on any machine: three strips, in turn.
        ws.send(json.dumps({"type": "config", "budget_ms": 1, "detector": "hog"}))
        receive_json(ws)
        answers = []
        for jpeg in frames(video_path, 8):
            ws.send(jpeg)
            answers.append(receive_json(ws))
            time.sleep(0.05)
    assert answers[0]["detection"] == "full"  # nobody tracked yet: the whole frame
    later = [a["detection"] for a in answers[1:]]
    assert all(d.startswith("strip ") for d in later), later
    assert len(set(later)) >= 2  # the strips take turns
    ids = [{p["track_id"] for p in a["persons"]} for a in answers]  # type: ignore[attr-defined]
    assert len(ids[0] & ids[-1]) >= 2  # people stay tracked across strips
