"""Nothing a client sends may kill the service: streams of real video at every resolution, hostile
boxes, and faults inside the pipeline, against real servers on loopback.

The regressions of issue 16 are here: a stream of vtest.avi at its native 768 × 576 died when a
tracked person walked out of the frame; a 15000 px box made a 1.1 GB crop; a 1e12 px box was a 500.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import cv2
import httpx
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from facing.bench.memory import rss_mib
from facing.service.config.memory import BODY_COPIES, FRAME_SLOT_MIB
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detectors_for
from facing.service.perception.detectors.base import Detections
from facing.service.perception.detectors.hog import HogDetector
from facing.service.serving.http.app import create_app
from tests.frames import encode, frame_rgb, video_jpegs
from tests.integration.conftest import serve_in_thread, start_server, stop, wait_ready

pytestmark = pytest.mark.slow
FPS = 7.0


def ws_url(http_url: str) -> str:
    return http_url.replace("http://", "ws://") + "/v1/stream"


def replay(ws: ClientConnection, jpegs: tuple[bytes, ...], fps: float = FPS) -> list[dict[str, Any]]:
    """Send the frames at ``fps`` with their video timestamps, each once the last one is answered
    (so none is dropped for being late) and never sooner than 1/fps after the last (a client that
    fell behind and caught up in a burst would be refused, rightly, for exceeding the server's
    frame-rate limit); every answer, in order."""
    answers = []
    last_sent = -np.inf
    for i, jpeg in enumerate(jpegs):
        time.sleep(max(0.0, last_sent + 1 / fps - time.monotonic()))
        last_sent = time.monotonic()
        ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": i / fps}))
        ws.send(jpeg)
        answers.append(json.loads(ws.recv(timeout=30)))
    return answers


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[str, int]]:
    """A default server of this module's own, whose memory the tests read."""
    process, url = start_server([])
    try:
        wait_ready(process, url)
        yield url, process.pid
    finally:
        stop(process)


@pytest.mark.parametrize(
    ("size", "last", "config"),
    [
        (None, 400, {}),
        # Detection on every 30th frame: tracks are carried on their predicted boxes for 29 frames,
        # and walkers drift out of the view. Before the fix this killed the stream at frame 46.
        (None, 400, {"detect_every": 30}),
        # A budget under twice HOG's cost of a whole frame on any machine: the stream detects in
        # strips and carries the other tracks on predicted boxes, the path on which a box first left the frame.
        (None, 400, {"budget_ms": 1.0, "detector": "hog"}),
        ((1280, 720), 250, {"budget_ms": 1.0, "detector": "hog"}),
    ],
    ids=["768x576", "768x576-carried", "768x576-strips", "1280x720-strips"],
)
def test_a_stream_of_real_video_answers_every_frame_while_people_leave_the_view(
    server: tuple[str, int], size: tuple[int, int] | None, last: int, config: dict[str, object]
) -> None:
    url, _ = server
    jpegs = video_jpegs(100, last, size)
    with connect(ws_url(url), max_size=None) as ws:
        if config:
            ws.send(json.dumps({"type": "config", **config}))
            assert json.loads(ws.recv(timeout=30))["type"] == "config"
        answers = replay(ws, jpegs)
    assert [a.get("frame_id") for a in answers] == list(range(len(jpegs)))
    errors = [a for a in answers if a["type"] != "result"]
    assert not errors, errors[:3]
    if "budget_ms" in config:
        assert sum(a["detection"].startswith("strip") for a in answers) > len(answers) / 2
    width, height = size or (768, 576)
    for answer in answers:
        for person in answer["persons"]:
            x, y, w, h = person["box"]
            assert x >= 0 and y >= 0 and x + w <= width and y + h <= height, person["box"]


def test_hostile_boxes_are_refused_or_served_and_memory_stays_bounded(server: tuple[str, int]) -> None:
    url, pid = server
    jpeg = encode(frame_rgb())  # 768 × 576
    with httpx.Client(base_url=url, timeout=60) as client:

        def post(boxes: object) -> httpx.Response:
            return client.post("/v1/frames", params={"boxes": json.dumps(boxes)}, content=jpeg, headers={"Content-Type": "image/jpeg"})

        assert post([[100, 100, 60, 160]]).status_code == 200  # warm
        before = rss_mib(pid, "VmHWM")
        for boxes in ([[0, 0, 15000, 15000]], [[0, 0, 1e12, 1e12]], [[0, 0, 60000, 60000]] * 256):
            response = post(boxes)
            assert response.status_code == 422 and response.json()["error"]["code"] == "invalid_boxes", response.text
            assert "at most 4× the image's longer side" in response.json()["error"]["message"]
        largest = post([[-1000, -1000, 3072, 3072]] * 256)  # the biggest boxes accepted, as many as accepted
        assert largest.status_code == 200 and len(largest.json()["persons"]) == 256
        for boxes in ([[767.9, 575.9, 1, 1]], [[-3071, -3071, 3072, 3072]]):  # a sliver of a pixel inside
            assert post(boxes).status_code == 200
        grown = rss_mib(pid, "VmHWM") - before
    # Before the fix one 15000 px box took the server to 1.1 GB; a 768 × 576 frame is 1.3 MB.
    assert grown < 50, f"the server's memory high-water mark rose by {grown:.0f} MiB"


class FailingOnOddHeights(HogDetector):
    """A real HOG detector with an injected fault: frames of odd height raise an error nobody expects
    (height, since a stream that detects in vertical strips cuts the width, never the height)."""

    def detect(self, image: np.ndarray) -> Detections:
        if image.shape[0] % 2:
            raise ZeroDivisionError("an injected fault")
        return super().detect(image)


@pytest.fixture(scope="module")
def faulty_server() -> Iterator[str]:
    settings = load_settings(["--detectors.default", "hog"])
    detectors = {**detectors_for(settings), "hog": FailingOnOddHeights()}
    with serve_in_thread(create_app(settings, detectors=detectors)) as url:
        yield url


def internal_errors(url: str, where: str) -> float:
    text = httpx.get(f"{url}/metrics").text
    match = re.search(rf'^facing_internal_errors_total{{where="{where}"}} (\S+)$', text, re.MULTILINE)
    return float(match.group(1)) if match else 0.0


def test_a_frame_that_fails_is_answered_with_an_error_and_the_stream_goes_on(faulty_server: str) -> None:
    good, bad = encode(frame_rgb()[:480, :640]), encode(frame_rgb()[:481, :640])
    before = internal_errors(faulty_server, "stream")
    with connect(ws_url(faulty_server), max_size=None) as ws:
        # A budget HOG cannot meet on any machine: after the first frame the stream detects in strips.
        ws.send(json.dumps({"type": "config", "budget_ms": 1}))
        assert json.loads(ws.recv(timeout=30))["type"] == "config"
        answers = replay(ws, (good, bad, good, bad, bad, good))
    assert [a["frame_id"] for a in answers] == list(range(6))
    assert [a["type"] for a in answers] == ["result", "error", "result", "error", "error", "result"]
    for failed in answers[1::2][:1] + answers[3:5]:
        assert failed["error"]["code"] == "internal_error" and "logged" in failed["error"]["message"]
    assert answers[-1]["processed"] == 3
    assert internal_errors(faulty_server, "stream") == before + 3


def test_a_request_that_fails_is_a_counted_500_and_the_server_keeps_serving(faulty_server: str) -> None:
    before = internal_errors(faulty_server, "rest")
    with httpx.Client(base_url=faulty_server, timeout=60) as client:
        failed = client.post("/v1/frames", content=encode(frame_rgb()[:481, :640]), headers={"Content-Type": "image/jpeg"})
        assert failed.status_code == 500 and failed.json()["error"]["code"] == "internal_error"
        served = client.post("/v1/frames", content=encode(frame_rgb()[:480, :640]), headers={"Content-Type": "image/jpeg"})
        assert served.status_code == 200
    assert internal_errors(faulty_server, "rest") == before + 1


def test_a_stream_is_closed_with_a_code_when_the_server_shuts_down() -> None:
    process, url = start_server([])
    try:
        wait_ready(process, url)
        with connect(ws_url(url), max_size=None) as ws:
            ws.send(encode(frame_rgb()))
            assert json.loads(ws.recv(timeout=30))["type"] == "result"
            process.terminate()
            with pytest.raises(ConnectionClosed) as closed:
                ws.recv(timeout=30)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1012  # service restart
    finally:
        stop(process)


# The memory bound of docs/limits.md: above the idle server, each frame in flight costs at most
# FRAME_SLOT_MIB at the largest image accepted, and each open connection at most three copies of its body.


def test_the_largest_requests_at_once_stay_under_the_memory_bound_the_readme_states() -> None:
    connections = 16
    process, url = start_server([], env={"FACING_LIMITS__MAX_CONNECTIONS": str(connections)})
    try:
        wait_ready(process, url)
        httpx.post(f"{url}/v1/frames", content=encode(frame_rgb()), headers={"Content-Type": "image/jpeg"}, timeout=60)
        idle = rss_mib(process.pid, "VmHWM")
        largest = cv2.resize(frame_rgb(), (4096, 4096), interpolation=cv2.INTER_LINEAR)  # max_pixels, as a client may send
        bodies = [(encode(largest, quality=80), "image/jpeg"), (encode(largest[::2, ::2], fmt="PNG"), "image/png")]

        def post(i: int) -> int:
            body, content_type = bodies[i % 2]
            side = 4 * 4096 if i % 2 == 0 else 4 * 2048
            params = {"boxes": json.dumps([[-side / 2, -side / 2, side, side]] * 256)} if i % 3 == 0 else {}
            with httpx.Client(timeout=300) as client:
                return client.post(f"{url}/v1/frames", params=params, content=body, headers={"Content-Type": content_type}).status_code

        marks = []
        for _ in range(2):  # the same burst twice: the bound holds for a server that has served one already
            with ThreadPoolExecutor(connections) as pool:
                codes = list(pool.map(post, range(connections)))
            assert set(codes) <= {200, 503}, codes  # 503: the app's answer past its request slots (limits.max_connections)
            # The bound is tested on frames that ran: at least as many as the server analyses at once.
            assert codes.count(200) >= load_settings([]).limits.max_concurrent_frames, codes
            marks.append(rss_mib(process.pid, "VmHWM") - idle)
    finally:
        stop(process)
    frames_at_once = load_settings([]).limits.max_concurrent_frames
    bound = frames_at_once * FRAME_SLOT_MIB + connections * BODY_COPIES * max(len(b) for b, _ in bodies) / 2**20
    # Which frames overlap at the peak is the scheduler's choice, so one burst's mark moves by up to a
    # frame (396 then 557 MiB once in CI); the bound is what holds.
    assert max(marks) <= bound, f"{marks} MiB above idle; the limits page's bound is {bound:.0f} MiB"
