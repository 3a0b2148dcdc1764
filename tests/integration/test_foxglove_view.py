"""The live Foxglove view of a real server's stream, seen by a client of the Foxglove WebSocket
protocol, and the MCAP recording of the same, read back with the ``mcap`` reader."""

from __future__ import annotations

import json
import math
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from websockets.sync.client import connect

from tests.foxglove_client import FoxgloveClient, Received, connect_foxglove, read_recording
from tests.frames import encode, frame_rgb
from tests.integration.conftest import free_port, start_server, stop, wait_ready

pytestmark = pytest.mark.slow

CAMERA = {"fx": 800.0, "fy": 800.0, "cx": 384.0, "cy": 288.0, "height_m": 7.0, "pitch_rad": 0.6}
ROBOT = {"x": 1.0, "y": 2.0, "yaw": 0.5}
PREFIX = "/facing/stream-1"
SCHEMAS = {
    f"{PREFIX}/image": "foxglove.CompressedImage",
    f"{PREFIX}/annotations": "foxglove.ImageAnnotations",
    f"{PREFIX}/scene": "foxglove.SceneUpdate",
    f"{PREFIX}/goal": "foxglove.PoseInFrame",
    f"{PREFIX}/second_look": "foxglove.PoseInFrame",
    f"{PREFIX}/calibration": "foxglove.CameraCalibration",
    f"{PREFIX}/tf": "foxglove.FrameTransforms",
}
FRAMES = 6
FIRST_STAMP_S = 1000.0


def stamp_ns(i: int) -> int:
    return int(round((FIRST_STAMP_S + 0.2 * i) * 1e9))


def stream_frames(server_url: str, client: FoxgloveClient | None) -> list[dict[str, Any]]:
    """FRAMES vtest.avi frames through a stream with a camera and a robot pose, one at a time."""
    answers = []
    with connect(server_url.replace("http://", "ws://") + "/v1/stream", max_size=None) as ws:
        ws.send(json.dumps({"type": "config", "camera": CAMERA, "robot": ROBOT}))
        json.loads(ws.recv(timeout=30))
        if client is not None:  # the stream's channels are advertised once it opens
            client.wait_for_topics(set(SCHEMAS))
            assert {topic: c["schemaName"] for topic, c in client.topics().items() if topic in SCHEMAS} == SCHEMAS
            client.subscribe_all()
            client.pump(0.5)
        for i in range(FRAMES):
            ws.send(json.dumps({"type": "frame", "frame_id": i, "timestamp": FIRST_STAMP_S + 0.2 * i}))
            ws.send(encode(frame_rgb(100 + 5 * i)))
            answers.append(json.loads(ws.recv(timeout=60)))
            if client is not None:
                client.pump(0.3)
    if client is not None:
        client.pump(1.0)
    return answers


def by_time(messages: list[Received], topic: str) -> dict[int, Any]:
    """A topic's messages by the capture time they carry (their log time is the server's wall clock)."""
    found = {}
    for r in messages:
        if r.topic == topic:
            (stamp,) = r.stamps_ns()  # every timestamp in a message is its frame's
            found[stamp] = r.message
    return found


def check_view(messages: list[Received], answers: list[dict[str, Any]]) -> None:
    """Every frame's answer on every topic: a label per person, an arrow per placed one, the
    nearest one's goal, the transforms and the image as the client sent it."""
    for i, answer in enumerate(answers):
        at = stamp_ns(i)
        persons = answer["persons"]
        placed = [p for p in persons if p["position"] is not None]
        assert persons and placed, "vtest.avi frames have people on the floor"
        annotations = by_time(messages, f"{PREFIX}/annotations")[at]
        assert sorted(t.text for t in annotations.texts) == sorted(
            f"#{p['track_id']} {round(p['fused']['continuous_deg'])}° c{p['orientation']['class']}" for p in persons
        )
        assert len(annotations.points) == 2 * len(persons)  # a box and an arrow each
        scene = by_time(messages, f"{PREFIX}/scene")[at]
        assert {e.id for e in scene.entities} == {f"person-{p['track_id']}" for p in placed}
        assert all(e.frame_id == "map" for e in scene.entities)
        image = by_time(messages, f"{PREFIX}/image")[at]
        assert image.format == "jpeg" and image.data[:3] == b"\xff\xd8\xff"
        tf = by_time(messages, f"{PREFIX}/tf")[at]
        assert [(t.parent_frame_id, t.child_frame_id) for t in tf.transforms] == [
            ("map", "stream-1/base_link"),
            ("stream-1/base_link", "stream-1/camera"),
            ("stream-1/camera", "stream-1/camera_optical"),
        ]
        assert image.frame_id == "stream-1/camera_optical"
        assert math.isclose(tf.transforms[1].translation.z, CAMERA["height_m"])
        nearest = min(placed, key=lambda p: p["position"]["range_m"])
        goal = by_time(messages, f"{PREFIX}/goal")[at]
        assert goal.frame_id == "map"
        # The view publishes the planner's goal as it is; the JSON answer rounds it to 0.1 mm.
        assert math.isclose(goal.pose.position.x, nearest["goal"]["x"], abs_tol=5e-5)
        assert math.isclose(goal.pose.position.y, nearest["goal"]["y"], abs_tol=5e-5)
        arrow = next(e for e in scene.entities if e.id == f"person-{nearest['track_id']}").arrows[0]
        c, s = math.cos(ROBOT["yaw"]), math.sin(ROBOT["yaw"])
        x, y = nearest["position"]["x"], nearest["position"]["y"]
        assert math.isclose(arrow.pose.position.x, ROBOT["x"] + c * x - s * y, abs_tol=1e-6)
        assert math.isclose(arrow.pose.position.y, ROBOT["y"] + s * x + c * y, abs_tol=1e-6)


def test_a_foxglove_client_sees_the_streams_people_and_the_recording_reads_back(tmp_path: Path) -> None:
    port, recording = free_port(), tmp_path / "view.mcap"
    before_ns = time.time_ns()
    log_path = tmp_path / "server.log"
    process, url = start_server(["--foxglove.port", str(port), "--foxglove.record", str(recording)], log_path=log_path)
    try:
        wait_ready(process, url)
        with connect_foxglove(port) as client:
            answers = stream_frames(url, client)
            # The stream is closed: its channels are taken back.
            assert not set(SCHEMAS) & set(client.topics())
        check_view(client.received, answers)
        # Trails: the same person's scene entity gathers the floor positions of the frames before.
        last_scene = by_time(client.received, f"{PREFIX}/scene")[stamp_ns(FRAMES - 1)]
        assert any(len(e.lines[0].points) >= 3 for e in last_scene.entities if e.lines)
    finally:
        stop(process)
    after_ns = time.time_ns()
    assert "Traceback" not in log_path.read_text()
    recorded = read_recording(recording)
    assert {r.topic for r in recorded} == set(SCHEMAS)
    check_view(recorded, answers)
    # Logged when the server received each frame, on the wall clock: never at the capture stamps.
    for seen in (client.received, recorded):
        assert all(before_ns <= r.log_time_ns <= after_ns for r in seen)


def test_a_taken_port_or_an_existing_recording_stops_the_start_with_a_message(tmp_path: Path) -> None:
    existing = tmp_path / "old.mcap"
    existing.write_bytes(b"")
    for flags, said in (
        (["--foxglove.record", str(existing)], "exists: a recording is never written over"),
        (["--foxglove.record", str(tmp_path / "no" / "such.mcap")], "is not a folder"),
    ):
        process, _ = start_server(flags, log_path=tmp_path / "log")
        assert process.wait(timeout=60) == 2
        assert said in (tmp_path / "log").read_text()
    with taken_port() as port:
        process, _ = start_server(["--foxglove.port", str(port)], log_path=tmp_path / "log")
        assert process.wait(timeout=60) == 2
        assert f"the Foxglove view cannot listen on 127.0.0.1:{port}" in (tmp_path / "log").read_text()


@contextmanager
def taken_port() -> Iterator[int]:
    """A port some other program listens on."""
    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        yield int(other.getsockname()[1])
