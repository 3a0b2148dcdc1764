"""The examples of the README and the documentation pages run as written, against real servers on
loopback, and answer as they show (tests/docs.py: how the pages mark them)."""

from __future__ import annotations

import json
import math
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import cv2
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from websockets.sync.client import connect

from tests.docs import example, example_output
from tests.foxglove_client import connect_foxglove, read_recording
from tests.frames import encode, frame_rgb
from tests.integration.conftest import REPO, free_port, stop, wait_ready

pytestmark = pytest.mark.slow


# The pages show the numbers a frame gives, rounded as the server rounds them. The libraries the
# lock allows may move the last digit (onnxruntime once moved a probability from 0.037958 to
# 0.037959), so a number agrees within 0.1 % or 1e-4, whichever is larger: far below any change of
# class, box or angle that a reader would notice, which still fails.
REL_TOL, ABS_TOL = 1e-3, 1e-4


def agrees(shown: Any, answer: Any) -> bool:
    """``answer`` is what ``shown`` shows: the same keys, lengths, strings and classes, numbers within the tolerance."""
    if isinstance(shown, dict):
        return isinstance(answer, dict) and shown.keys() == answer.keys() and all(agrees(shown[k], answer[k]) for k in shown)
    if isinstance(shown, list):
        return isinstance(answer, list) and len(shown) == len(answer) and all(map(agrees, shown, answer))
    if isinstance(shown, float) or (isinstance(answer, float) and isinstance(shown, int) and not isinstance(shown, bool)):
        return (
            isinstance(answer, int | float)
            and not isinstance(answer, bool)
            and math.isclose(shown, answer, rel_tol=REL_TOL, abs_tol=ABS_TOL)
        )
    return type(shown) is type(answer) and shown == answer


def test_agreement_allows_the_last_digit_and_nothing_a_reader_would_see() -> None:
    shown = {"class": 3, "probabilities": [0.037958, 0.42773], "box": [498.49, 212.77], "sources": ["net"], "goal": None}
    assert agrees(shown, {**shown, "probabilities": [0.037959, 0.427731]})
    assert not agrees(shown, {**shown, "class": 2})
    assert not agrees(shown, {**shown, "probabilities": [0.0385, 0.42773]})
    assert not agrees(shown, {**shown, "box": [499.5, 212.77]})
    assert not agrees(shown, {**shown, "sources": ["net", "landmarks"]})
    assert not agrees(shown, {**shown, "goal": {"x": 0.0}})
    assert not agrees(shown, {k: v for k, v in shown.items() if k != "goal"})


def run_example(block: str, url: str, cwd: Path) -> str:
    """A shell example as a user runs it, against the test's server and this Python."""
    script = block.replace("http://127.0.0.1:8000", url).replace(".venv/bin/python", sys.executable)
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=cwd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{script}\n{done.stderr}"
    return done.stdout


def test_the_curl_examples_run_as_written_and_answer_as_the_pages_show(server_url: str, tmp_path: Path) -> None:
    answer = json.loads(run_example(example("frames-curl"), server_url, tmp_path))
    shown = json.loads("\n".join(line for line in example_output("frames-curl").splitlines() if line.strip() != "…"))
    # The sample shows some of the persons, every field of each, with the numbers this frame gives.
    assert set(shown) == set(answer) and shown["image"] == answer["image"]
    for person in shown["persons"]:
        assert any(agrees(person, found) for found in answer["persons"]), (person, answer["persons"])
    for block in (example("frames-boxes"), example("crops")):  # each runs, and each curl answers JSON without an error
        output, decoder, answers = run_example(block, server_url, tmp_path).strip(), json.JSONDecoder(), []
        while output:
            body, end = decoder.raw_decode(output)
            answers.append(body)
            output = output[end:].lstrip()
        assert len(answers) == block.count("curl ")
        for body in answers:
            assert "error" not in body and (body.get("persons") or body.get("crops")), body


def make_frame(cwd: Path, url: str) -> None:
    """frame.jpg as the first example makes it."""
    run_example(example("frames-curl").split("\ncurl")[0], url, cwd)


def run_python(code: str, url: str, cwd: Path) -> str:
    """A Python example as a user runs it, against the test's server."""
    script = code.replace("http://127.0.0.1:8000", url).replace("ws://127.0.0.1:8000", url.replace("http://", "ws://"))
    done = subprocess.run([sys.executable, "-c", script], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{script}\n{done.stderr[-3000:]}"
    return done.stdout


def test_the_websocket_example_runs_and_prints_tracks(server_url: str, tmp_path: Path) -> None:
    lines = run_python(example("stream-python"), server_url, tmp_path).splitlines()
    assert len(lines) == 20 and [int(line.split()[0]) for line in lines] == list(range(20))
    assert "[(" in lines[-1]  # the tracks' ids, fused θ and still time of the last frame


def test_the_planner_example_answers_as_the_page_shows(server_url: str, tmp_path: Path) -> None:
    answer = json.loads(run_example(example("plan-curl"), server_url, tmp_path))
    shown = json.loads(example_output("plan-curl").replace('["… 64 of them …"]', "[]"))
    assert set(shown) == set(answer)
    assert agrees(shown["goal"], answer["goal"]) and agrees(shown["second_look"], answer["second_look"]), answer
    assert len(answer["candidates"]) == 64


def test_the_look_twice_example_runs_on_a_stored_map(server_url: str, tmp_path: Path) -> None:
    """The planner page's fragment, given what it takes from the text around it: a client, a camera,
    a robot, a frame of people sent with both, and a stored map called 'home'."""
    fragment = example("look-twice")
    make_frame(tmp_path, server_url)
    prelude = (
        "from facing.client import FacingClient\n"
        "facing = FacingClient('http://127.0.0.1:8000')\n"
        "camera = {'fx': 800.0, 'fy': 800.0, 'cx': 384.0, 'cy': 288.0, 'height_m': 7.0, 'pitch_rad': 0.6}\n"
        "robot = {'x': 0.0, 'y': 0.0, 'yaw': 0.0}\n"
        "facing.put_map('home', {'resolution': 0.1, 'width': 300, 'height': 300, 'origin': [-15.0, -15.0, 0.0], 'data': [0] * 90000})\n"
        "jpeg = open('frame.jpg', 'rb').read()\n"
        "frame = facing.classify_frame(jpeg, camera=camera, robot=robot, map_id='home')\n"
    )
    output = run_python(prelude + fragment + "print(plan.goal is not None, look is not None)\n", server_url, tmp_path)
    assert output.split() == ["True", "True"]


def test_the_client_examples_run_as_written(server_url: str, tmp_path: Path) -> None:
    make_frame(tmp_path, server_url)
    lines = run_python(example("client-python"), server_url, tmp_path).splitlines()
    assert len(lines) >= 3 and "Goal" in "".join(lines)  # persons, the plan's goal, the stream's answer
    lines = run_python(example("readme-client"), server_url, tmp_path).splitlines()
    assert len(lines) >= 2 and lines[-1].startswith("Goal(")  # the persons, then the plan's goal


def test_the_cli_examples_run_where_the_machine_allows(server_url: str, tmp_path: Path) -> None:
    """The image line as written, the video line on its first 30 frames; the camera line needs a
    camera, which these machines lack."""
    image, video, camera = example("client-cli").strip().splitlines()
    assert "--camera 0" in camera
    make_frame(tmp_path, server_url)
    cli = f"FACING_URL={server_url} {Path(sys.executable).with_name('facing-client')}"
    answer = json.loads(run_example(image.replace(".venv/bin/facing-client", cli), server_url, tmp_path))
    assert answer["persons"] and (tmp_path / "frame-drawn.jpg").stat().st_size > 0
    run_example(video.replace(".venv/bin/facing-client stream", f"{cli} stream --max-frames 30"), server_url, tmp_path)
    assert (tmp_path / "annotated.webm").stat().st_size > 0


def served_as_written(command: str, tmp_path: Path) -> tuple[subprocess.Popen[bytes], str]:
    """A command that starts a server, started as written but on free ports (the pages' 8001 for the
    server and 8765 for the Foxglove view replaced), and ready."""
    words = shlex.split(command.replace(".venv/bin/python", sys.executable))
    foxglove, port = str(free_port()), free_port()
    assert "8001" in words, "the pages start a second server on 8001, beside one on 8000"
    words = [foxglove if w == "8765" else str(port) if w == "8001" else w for w in words]
    with (tmp_path / "server.log").open("wb") as log:
        process = subprocess.Popen(words, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    wait_ready(process, url)
    return process, foxglove


def test_the_bag_examples_run_as_written(tmp_path: Path) -> None:
    (tmp_path / "runs").mkdir()
    output = run_example(example("bag"), "http://127.0.0.1:8000", tmp_path)
    assert "wrote 20 frames on /camera/image_raw to runs/vtest-bag" in output
    assert "20 frames of /camera/image_raw" in output and "written to runs/vtest-facing" in output
    assert list((tmp_path / "runs" / "vtest-facing").glob("*.mcap"))
    with AnyReader([tmp_path / "runs" / "vtest-facing"], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        topics = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
    assert {"/facing/persons", "/facing/positions", "/facing/markers", "/facing/goal", "/camera/image_raw"} <= set(topics)
    assert topics["/facing/goal"].header.frame_id == "map"
    # The Foxglove recording of the same bag, as the Foxglove part shows it.
    run_example(example("bag-foxglove-record"), "http://127.0.0.1:8000", tmp_path)
    recorded = {r.topic for r in read_recording(tmp_path / "runs" / "vtest-view.mcap")}
    assert {"/facing/bag/image", "/facing/bag/annotations", "/facing/bag/scene", "/facing/bag/goal", "/facing/bag/tf"} <= recorded


def test_the_foxglove_server_example_runs_as_written(tmp_path: Path) -> None:
    live = example("foxglove-server")
    assert "--foxglove.port 8765" in live
    process, foxglove_port = served_as_written(live.strip(), tmp_path)
    try:
        with connect_foxglove(int(foxglove_port)) as client:
            assert client.server_info["name"] == "facing"
    finally:
        stop(process)


def test_the_birds_eye_example_gives_the_page_floor_positions_and_goals(tmp_path: Path) -> None:
    process, _ = served_as_written(example("birds-eye-server").strip(), tmp_path)
    port = process.args[process.args.index("--server.port") + 1]  # type: ignore[union-attr]
    try:
        with connect(f"ws://127.0.0.1:{port}/v1/stream", max_size=None) as ws:
            ws.send(json.dumps({"type": "config", "robot": {"x": 0.0, "y": 0.0, "yaw": 0.0}}))  # as the page sends it
            ws.recv(timeout=30)
            ws.send(encode(cv2.resize(frame_rgb(100), (640, 480), interpolation=cv2.INTER_AREA)))
            answer = json.loads(ws.recv(timeout=60))
    finally:
        stop(process)
    assert answer["persons"] and all(p["position"] is not None and p["goal"] is not None for p in answer["persons"])


def test_the_ros2_node_example_answers_a_robots_camera(tmp_path: Path, video_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The node as the robots page starts it, on loopback DDS, answering a camera driver's frame."""
    import os
    import signal

    from cyclonedds.domain import DomainParticipant

    from facing.service.robots.camera_bag import video_frames
    from tests import ros2_types
    from tests.ros2_robot import Robot

    monkeypatch.setenv("CYCLONEDDS_URI", ros2_types.loopback_config())
    monkeypatch.setenv("ROS_DOMAIN_ID", str(40 + os.getpid() % 150))
    words = shlex.split(example("ros2-node").strip().replace(".venv/bin/python", sys.executable))
    process = subprocess.Popen(words, cwd=REPO, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stderr is not None
        while not (line := process.stderr.readline()).strip().endswith("ready"):
            assert line, "the node ended before it was ready"
        robot = Robot(DomainParticipant(int(os.environ["ROS_DOMAIN_ID"])), compressed=True)
        robot.wait_for_the_node()
        (_, rgb), *_ = video_frames(video_path, 1)
        answer = robot.wait_for_answer(robot.publish(0, rgb))
        # No mount on tf: --camera-height-m places the camera, so the walkers get floor positions.
        assert answer.persons and any(p.has_pose for p in answer.persons) and answer.pose_frame_id == "base_footprint"
        process.send_signal(signal.SIGINT)
        _, rest = process.communicate(timeout=30)
        assert process.returncode == 0 and "stopped: 1 frames received, 1 answered" in rest
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
