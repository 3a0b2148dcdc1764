"""3D landmarks on every route of a real server started with the robot's landmark setting:
detector boxes, client-given boxes, crops and the stream."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from websockets.sync.client import connect

from facing.bench.fit_head import CHOSEN_VARIANT, CHOSEN_WEIGHT
from facing.service.perception.bundled import BUNDLED_HEAD
from facing.service.perception.pipeline import tallest
from tests.frames import encode, frame_rgb, gt_boxes
from tests.integration.conftest import running_server, start_server, stop, wait_ready

pytestmark = pytest.mark.slow
LANDMARK_PEOPLE = 2


@pytest.fixture(scope="module")
def landmark_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    log_path = tmp_path_factory.mktemp("landmarks") / "server.log"
    process, url = start_server(
        ["--detectors.default", "movenet", "--detectors.movenet.size", "512"],
        env={"FACING_LANDMARKS__PEOPLE": str(LANDMARK_PEOPLE)},
        log_path=log_path,
    )
    try:
        wait_ready(process, url)
        yield url
    finally:
        stop(process)
        assert "Traceback" not in log_path.read_text()


def with_landmarks(persons: list[dict[str, object]]) -> list[int]:
    return [i for i, p in enumerate(persons) if p["orientation"]["landmark_deg"] is not None]  # type: ignore[index]


def test_given_boxes_get_landmarks_for_the_tallest(landmark_server: str, video_path: Path) -> None:
    boxes = gt_boxes()
    response = httpx.post(
        f"{landmark_server}/v1/frames",
        params={"boxes": json.dumps(boxes.tolist())},
        content=encode(frame_rgb()),
        headers={"Content-Type": "image/jpeg"},
        timeout=30,
    )
    assert response.status_code == 200, response.text
    body = response.json()
    assert set(with_landmarks(body["persons"])) == set(tallest(boxes, LANDMARK_PEOPLE))
    for i in with_landmarks(body["persons"]):
        orientation = body["persons"][i]["orientation"]
        assert "landmarks" in orientation["sources"] and 0 <= orientation["landmark_confidence"] <= 1
    assert body["timings_ms"]["landmarks"] > 0


def test_detected_people_get_landmarks_beside_their_keypoints(landmark_server: str, video_path: Path) -> None:
    body = httpx.post(
        f"{landmark_server}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=30
    ).json()
    read = with_landmarks(body["persons"])
    assert len(read) == min(LANDMARK_PEOPLE, len(body["persons"])) > 0
    heights = [p["box"][3] for p in body["persons"]]
    assert min(heights[i] for i in read) >= max((h for i, h in enumerate(heights) if i not in read), default=0)
    assert any("keypoints" in body["persons"][i]["orientation"]["sources"] for i in read)


def test_crops_get_landmarks(landmark_server: str, video_path: Path) -> None:
    frame = frame_rgb()
    crops = []
    for x, y, w, h in gt_boxes()[:3]:
        crops.append(encode(frame[int(y) : int(y + h), int(x) : int(x + w)]))
    files = [("images", (f"crop{i}.jpg", data, "image/jpeg")) for i, data in enumerate(crops)]
    body = httpx.post(f"{landmark_server}/v1/crops", files=files, timeout=30).json()
    assert len(body["crops"]) == 3
    assert len([c for c in body["crops"] if c["landmark_deg"] is not None]) == LANDMARK_PEOPLE


def test_a_stream_carries_landmarks(landmark_server: str, video_path: Path) -> None:
    with connect(landmark_server.replace("http://", "ws://") + "/v1/stream", max_size=None) as ws:
        ws.send(encode(frame_rgb()))
        answer = json.loads(ws.recv(timeout=30))
    assert answer["type"] == "result", answer
    assert len(with_landmarks(answer["persons"])) == min(LANDMARK_PEOPLE, len(answer["persons"]))


def test_a_stream_short_of_budget_reads_one_person_a_frame_in_turn(landmark_server: str, video_path: Path) -> None:
    answers = []
    with connect(landmark_server.replace("http://", "ws://") + "/v1/stream", max_size=None) as ws:
        # A budget that every frame overruns on any machine, however idle or fast: after the first
        # frame's reading, the tallest person alone. (How the share follows a budget the frame only
        # nearly spends is tested on given timings: tests/service/frames/test_budget.py.)
        ws.send(json.dumps({"type": "config", "budget_ms": 1}))
        assert json.loads(ws.recv(timeout=30))["budget_ms"] == 1
        for frame in range(100, 104):
            ws.send(encode(frame_rgb(frame)))
            answers.append(json.loads(ws.recv(timeout=30)))
    assert all(a["type"] == "result" for a in answers), answers
    read = [len(with_landmarks(a["persons"])) for a in answers]
    assert read[0] == min(LANDMARK_PEOPLE, len(answers[0]["persons"]))  # nothing measured yet: all of them
    assert read[1:] == [1, 1, 1]


def test_a_tight_budget_with_movenet_detects_the_whole_frame_every_few_frames_not_strips(landmark_server: str, video_path: Path) -> None:
    # MoveNet scales any input to its own size, so a strip would cost it what the frame does. A 1 ms
    # budget is less than half of a whole frame's detection on any machine: the whole frame every third frame.
    answers = []
    with connect(landmark_server.replace("http://", "ws://") + "/v1/stream", max_size=None) as ws:
        ws.send(json.dumps({"type": "config", "budget_ms": 1}))
        json.loads(ws.recv(timeout=30))
        for frame in range(100, 108):
            ws.send(encode(frame_rgb(frame)))
            answers.append(json.loads(ws.recv(timeout=30)))
    detections = [a["detection"] for a in answers]
    assert not any(d.startswith("strip") for d in detections), detections
    assert detections == ["full", "none", "none", "full", "none", "none", "full", "none"], detections
    assert answers[0]["persons"]
    for before, after in zip(answers, answers[1:]):
        if after["detection"] == "none":  # the tracks carry the people between detections
            assert len(after["persons"]) == len(before["persons"])


def test_the_paper_preset_is_said_in_the_log_and_in_v1_model_and_serves_the_net_alone(tmp_path: Path) -> None:
    from facing.service.config.settings import PRESETS

    log_path = tmp_path / "server.log"
    with running_server(["--preset", "paper"], log_path=log_path) as url:
        serving = httpx.get(f"{url}/v1/model", timeout=30).json()["serving"]
        body = httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60).json()
    paper = PRESETS["paper"]
    assert serving["preset"] == "paper" and serving["detector"] == paper["detectors"]["default"] == "hog"
    assert serving["landmark_people"] == paper["landmarks"]["people"] == 0 and serving["head"] is None
    assert f"serving with preset paper, detector hog (of {', '.join(serving['detectors'])}), no landmark pass" in log_path.read_text()
    assert body["persons"] and all(p["orientation"]["sources"] == ["net"] for p in body["persons"])
    assert "landmarks" not in body["timings_ms"]


def test_a_server_says_its_detector_and_landmark_pass_in_v1_model(landmark_server: str) -> None:
    serving = httpx.get(f"{landmark_server}/v1/model", timeout=30).json()["serving"]
    assert serving["preset"] is None and serving["detector"] == "movenet" and serving["landmark_people"] == LANDMARK_PEOPLE
    assert serving["head"] is None  # off unless asked for (docs/training.md)


PETS_LIKE_CAMERA = '{"fx": 800, "fy": 800, "cx": 384, "cy": 288, "height_m": 7.0, "pitch_rad": 0.3}'


def test_a_server_asked_for_the_head_says_which_and_pools_it_into_everyone_read(tmp_path: Path) -> None:
    log_path = tmp_path / "server.log"
    # The head is for eye level: PETS's people would put this frame's camera 7 m up and leave it out,
    # so the view is taken as eye level here (as a robot's camera is).
    with running_server(["--landmarks.head", "true", "--landmarks.view-from-people", "false"], log_path=log_path) as url:
        serving = httpx.get(f"{url}/v1/model", timeout=30).json()["serving"]
        body = httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60).json()
        elevated = httpx.post(
            f"{url}/v1/frames",
            params={"camera": PETS_LIKE_CAMERA},
            content=encode(frame_rgb()),
            headers={"Content-Type": "image/jpeg"},
            timeout=60,
        ).json()
    # The bundled head, as its metadata says and as facing train-head writes it (bench.fit_head's choice).
    assert serving["head"] == {"path": str(BUNDLED_HEAD), "variant": CHOSEN_VARIANT, "weight": CHOSEN_WEIGHT, "appearance": False}
    assert f"with the learned head {CHOSEN_VARIANT} (weight {CHOSEN_WEIGHT:g})" in log_path.read_text()
    assert body["persons"] and all(p["orientation"]["sources"] == ["landmarks", "head"] for p in body["persons"])
    assert body["timings_ms"]["head"] > 0
    # Seen from above (a camera model 7 m up), the head is left out.
    assert elevated["persons"] and all("head" not in p["orientation"]["sources"] for p in elevated["persons"])
