"""Time that means one thing in the Foxglove view: a real stream into a real in-process server on
loopback, seen live by a Foxglove WebSocket client and recorded to MCAP (read back with the ``mcap``
reader). Each message's log time is when the server received its frame, on the wall clock; the
``timestamp`` fields inside are the capture time the client sent."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from websockets.sync.client import connect

from facing.service.config.settings import load_settings
from facing.service.serving.http.app import create_app
from tests.foxglove_client import Received, connect_foxglove, read_recording
from tests.frames import video_jpegs
from tests.integration.conftest import free_port, serve_in_thread

pytestmark = pytest.mark.slow

CAMERA = {"fx": 800.0, "fy": 800.0, "cx": 384.0, "cy": 288.0, "height_m": 7.0, "pitch_rad": 0.6}
ROBOT = {"x": 1.0, "y": 2.0, "yaw": 0.5}
# As the live page stamped frames before: seconds since the page loaded, 54 years before the wall clock.
CAPTURED_S = [1.7 + 0.2 * i for i in range(5)]
TOPICS = {"image", "annotations", "scene", "goal", "calibration", "tf"}  # second_look only where the planner gives one


def near_ns(a: int, b: int, tolerance_ns: int) -> bool:
    return abs(a - b) <= tolerance_ns


def test_log_times_are_the_servers_receive_times_and_timestamps_the_capture_times(tmp_path: Path) -> None:
    recording, port = tmp_path / "view.mcap", free_port()
    settings = load_settings(["--foxglove.port", str(port), "--foxglove.record", str(recording)])
    jpegs = video_jpegs(100, 100 + len(CAPTURED_S))  # one frame more: it goes without a timestamp
    windows: list[tuple[int, int]] = []  # each frame's (sent, answered) on the wall clock, ns
    before_ns = time.time_ns()
    with serve_in_thread(create_app(settings)) as url, connect_foxglove(port) as client:
        with connect(url.replace("http://", "ws://") + "/v1/stream", max_size=None) as ws:
            ws.send(json.dumps({"type": "config", "camera": CAMERA, "robot": ROBOT}))
            assert json.loads(ws.recv(timeout=30))["type"] == "config"
            client.wait_for_topics({f"/facing/stream-1/{name}" for name in TOPICS})
            client.subscribe_all()
            client.pump(0.5)
            for i, jpeg in enumerate(jpegs):
                header = {"type": "frame", "frame_id": i}
                if i < len(CAPTURED_S):
                    header["timestamp"] = CAPTURED_S[i]
                sent_ns = time.time_ns()
                ws.send(json.dumps(header))
                ws.send(jpeg)
                answer = json.loads(ws.recv(timeout=60))
                windows.append((sent_ns, time.time_ns()))
                assert answer["type"] == "result" and answer["frame_id"] == i, answer
                client.pump(0.3)
        client.pump(1.0)
    after_ns = time.time_ns()  # the server has stopped: the recording is whole
    live, recorded = client.received, read_recording(recording)
    for seen in (live, recorded):
        assert {r.topic.rsplit("/", 1)[1] for r in seen} >= TOPICS
        check_times(seen, windows, before_ns, after_ns)
    # The recording holds what the live view showed, at the same log times.
    assert sorted((r.topic, r.log_time_ns) for r in recorded) == sorted((r.topic, r.log_time_ns) for r in live)


def check_times(seen: list[Received], windows: list[tuple[int, int]], before_ns: int, after_ns: int) -> None:
    assert all(before_ns <= r.log_time_ns <= after_ns for r in seen), "a log time outside the run on the wall clock"
    for i, (sent_ns, answered_ns) in enumerate(windows):
        received = [r for r in seen if sent_ns <= r.log_time_ns <= answered_ns]
        # One log time per frame, on every topic: when the frame came in, between its sending and its answer.
        assert len({r.log_time_ns for r in received}) == 1, f"frame {i}: {sorted({r.log_time_ns for r in received})}"
        assert {r.topic.rsplit("/", 1)[1] for r in received} >= TOPICS, f"frame {i}"
        for r in received:
            stamps = r.stamps_ns()
            assert stamps, f"{r.topic} carries no timestamp"
            if i < len(CAPTURED_S):  # the capture time the client sent, to the nanosecond's rounding
                assert all(near_ns(s, round(CAPTURED_S[i] * 1e9), 1) for s in stamps), (r.topic, stamps, CAPTURED_S[i])
            else:  # a frame without a timestamp is stamped with its arrival on the wall clock, as it is logged
                assert all(near_ns(s, r.log_time_ns, 1_000) for s in stamps), (r.topic, stamps, r.log_time_ns)
    assert all(any(start <= r.log_time_ns <= end for start, end in windows) for r in seen), "a message of no frame"
