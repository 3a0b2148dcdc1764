"""The live ROS 2 node, ``python -m facing.service.robots.ros2``, as a robot meets it: a second,
independent DDS participant (its types written by hand from the ROS 2 ``.msg`` files,
``tests/ros2_types.py``) publishes vtest.avi's frames as a camera driver would, with its
``CameraInfo``, the camera's mount on ``/tf_static`` and a driving robot on ``/tf``, and reads what
comes back on the standard topics. Loopback only (``CYCLONEDDS_URI``), so CI runs it."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from cyclonedds.domain import DomainParticipant

from facing.service.robots.camera_bag import video_frames
from tests import ros2_types as ros
from tests.ros2_robot import Robot, publish_mount, stamp_ns
from tests.ros_bags import FIRST_STAMP_NS, PERIOD_NS, Mount, write_robot_bag

pytestmark = pytest.mark.slow


@pytest.fixture
def dds_env(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """The node's environment and the test's own: Cyclone DDS reads its configuration when a
    process's first participant joins the domain."""
    monkeypatch.setenv("CYCLONEDDS_URI", ros.loopback_config())
    monkeypatch.setenv("ROS_DOMAIN_ID", str(20 + os.getpid() % 200))
    return dict(os.environ)


@pytest.fixture
def node(dds_env: dict[str, str], request: pytest.FixtureRequest) -> Iterator[subprocess.Popen[str]]:
    topic = "/front_cam/image_raw/compressed" if getattr(request, "param", True) else "/front_cam/image_raw"
    # A budget no frame reaches: every frame detected whole and everyone read, as the bag command does.
    env = {**dds_env, "FACING_STREAM__BUDGET_MS": "1000000"}
    command = [sys.executable, "-m", "facing.service.robots.ros2", "--image-topic", topic]
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    lines = []
    while True:
        line = process.stderr.readline()
        assert line, f"the node ended before it was ready: {''.join(lines)}"
        lines.append(line)
        if line.strip().endswith("ready"):
            break
    process.lines = lines  # type: ignore[attr-defined]
    yield process
    if process.poll() is None:
        process.kill()
        process.communicate()


def stop(process: subprocess.Popen[str]) -> str:
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 0, stderr
    return "".join(process.lines) + stderr  # type: ignore[attr-defined]


@pytest.mark.parametrize("node", [True, False], ids=["compressed", "raw"], indirect=True)
def test_a_second_participant_gets_every_answer_on_the_standard_topics_with_its_images_stamps(
    node: subprocess.Popen[str], dds_env: dict[str, str], video_path: Path, tmp_path: Path
) -> None:
    compressed = "compressed" in " ".join(node.args)  # type: ignore[arg-type]
    frames = [rgb for _, rgb in video_frames(video_path, 5)]
    participant = DomainParticipant(int(dds_env["ROS_DOMAIN_ID"]))
    robot = Robot(participant, compressed)
    robot.wait_for_the_node()
    publish_mount(robot)
    # The first frame comes before any CameraInfo: answered, without positions, and said once.
    first = robot.wait_for_answer(robot.publish(0, frames[0], with_info=False))
    assert first.persons and not any(p.has_pose for p in first.persons)
    assert first.view_source in ("estimated", "assumed")  # no camera model yet: PETS's people may say it
    answers = [robot.wait_for_answer(robot.publish(index, rgb)) for index, rgb in enumerate(frames) if index > 0]
    log = stop(node)
    assert log.count("no CameraInfo on /front_cam/camera_info yet") == 1
    assert "stopped: 5 frames received, 5 answered, 0 replaced by a newer one, 0 failed" in log
    stamps = [FIRST_STAMP_NS + i * PERIOD_NS for i in range(1, 5)]
    assert [stamp_ns(a.header) for a in answers] == stamps
    assert all(a.view_source == "given" and a.camera_height == pytest.approx(Mount().z, abs=1e-6) for a in answers)
    assert sorted(stamp_ns(m.header) for m in robot.received["positions"]) == [FIRST_STAMP_NS, *stamps]
    assert sorted(stamp_ns(m.header) for m in robot.received["goals"]) == stamps
    for message in robot.received["tf"]:
        for t in message.transforms:
            q = t.transform.rotation
            assert all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)) and math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1, abs_tol=1e-9)
    # Positions where the bag command puts them for the same frames, mount and robot; goals that
    # follow the robot /tf moves.
    from facing.service.robots.bag import run_bag
    from tests.service.robots.test_robot_bag import read_bag

    write_robot_bag(tmp_path / "in", frames, compressed=compressed)
    bagged = read_bag(run_bag(tmp_path / "in", tmp_path / "out", progress=False).out)[0]
    for live, (_, offline, _) in zip(answers, bagged["/facing/persons"][1:]):
        live_points = sorted((round(p.pose.position.x, 3), round(p.pose.position.y, 3)) for p in live.persons)
        offline_points = sorted((round(p.pose.position.x, 3), round(p.pose.position.y, 3)) for p in offline.persons)
        assert len(live_points) == len(offline_points)
        assert np.allclose(live_points, offline_points, atol=2e-3)
    live_goals = {stamp_ns(m.header): (m.pose.position.x, m.pose.position.y) for m in robot.received["goals"]}
    offline_goals = {stamp_ns(m.header): (m.pose.position.x, m.pose.position.y) for _, m, _ in bagged["/facing/goal"]}
    for at in stamps:
        assert live_goals[at] == pytest.approx(offline_goals[at], abs=2e-3)
