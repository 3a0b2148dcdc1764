"""The README's examples run as written, against a real server on loopback, and answer as it shows."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.test_readme import README

pytestmark = pytest.mark.slow


def section(heading: str) -> str:
    text = README.read_text()
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, re.DOTALL)


# The README shows the numbers a frame gives, rounded as the server rounds them. The libraries the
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
    """A README shell block as a user runs it, against the test's server and this Python."""
    script = block.replace("http://127.0.0.1:8000", url).replace(".venv/bin/python", sys.executable)
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=cwd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"{script}\n{done.stderr}"
    return done.stdout


def test_the_curl_examples_run_as_written_and_answer_as_the_readme_shows(server_url: str, tmp_path: Path) -> None:
    text = section("Classify a frame with curl")
    shell, (sample,) = blocks(text, "sh"), blocks(text, "json")
    answer = json.loads(run_example(shell[0], server_url, tmp_path))
    shown = json.loads("\n".join(line for line in sample.splitlines() if line.strip() != "…"))
    # The sample shows some of the persons, every field of each, with the numbers this frame gives.
    assert set(shown) == set(answer) and shown["image"] == answer["image"]
    for person in shown["persons"]:
        assert any(agrees(person, found) for found in answer["persons"]), (person, answer["persons"])
    for block in shell[1:]:  # given boxes, crops: each runs, and each curl answers JSON without an error
        output, decoder, answers = run_example(block, server_url, tmp_path).strip(), json.JSONDecoder(), []
        while output:
            body, end = decoder.raw_decode(output)
            answers.append(body)
            output = output[end:].lstrip()
        assert len(answers) == block.count("curl ")
        for body in answers:
            assert "error" not in body and (body.get("persons") or body.get("crops")), body


def make_frame(cwd: Path, url: str) -> None:
    """frame.jpg as the README's first example makes it."""
    run_example(blocks(section("Classify a frame with curl"), "sh")[0].split("\ncurl")[0], url, cwd)


def run_python(code: str, url: str, cwd: Path) -> str:
    """A README Python block as a user runs it, against the test's server."""
    script = code.replace("http://127.0.0.1:8000", url).replace("ws://127.0.0.1:8000", url.replace("http://", "ws://"))
    done = subprocess.run([sys.executable, "-c", script], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{script}\n{done.stderr[-3000:]}"
    return done.stdout


def test_the_websocket_example_runs_and_prints_tracks(server_url: str, tmp_path: Path) -> None:
    (code,) = blocks(section("Video over a WebSocket"), "python")
    lines = run_python(code, server_url, tmp_path).splitlines()
    assert len(lines) == 20 and [int(line.split()[0]) for line in lines] == list(range(20))
    assert "[(" in lines[-1]  # the tracks' ids, fused θ and still time of the last frame


def test_the_planner_example_answers_as_the_readme_shows(server_url: str, tmp_path: Path) -> None:
    text = section("Where to stand: the repositioning planner")
    shell, samples = blocks(text, "sh"), blocks(text, "json")
    answer = json.loads(run_example(shell[0], server_url, tmp_path))
    shown = json.loads(samples[0].replace('["… 64 of them …"]', "[]"))
    assert set(shown) == set(answer)
    assert agrees(shown["goal"], answer["goal"]) and agrees(shown["second_look"], answer["second_look"]), answer
    assert len(answer["candidates"]) == 64


def test_the_look_twice_example_runs_on_a_stored_map(server_url: str, tmp_path: Path) -> None:
    """The README's fragment, given what it takes from the text around it: a client, a camera, a
    robot, a frame of people sent with both, and a stored map called 'home'."""
    (fragment,) = blocks(section("Where to stand: the repositioning planner"), "python")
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


def test_the_client_example_runs_as_written(server_url: str, tmp_path: Path) -> None:
    (code,) = blocks(section("Python client and CLI"), "python")
    make_frame(tmp_path, server_url)
    lines = run_python(code, server_url, tmp_path).splitlines()
    assert len(lines) >= 3 and "Goal" in "".join(lines)  # persons, the plan's goal, the stream's answer


def test_the_cli_examples_run_where_the_machine_allows(server_url: str, tmp_path: Path) -> None:
    """The image line as written, the video line on its first 30 frames; the camera line needs a
    camera, which these machines lack."""
    (shell,) = blocks(section("Python client and CLI"), "sh")
    image, video, camera = shell.strip().splitlines()
    assert "--camera 0" in camera
    make_frame(tmp_path, server_url)
    cli = f"FACING_URL={server_url} {Path(sys.executable).with_name('facing-client')}"
    answer = json.loads(run_example(image.replace(".venv/bin/facing-client", cli), server_url, tmp_path))
    assert answer["persons"] and (tmp_path / "frame-drawn.jpg").stat().st_size > 0
    run_example(video.replace(".venv/bin/facing-client stream", f"{cli} stream --max-frames 30"), server_url, tmp_path)
    assert (tmp_path / "annotated.webm").stat().st_size > 0


def test_the_robots_example_runs_as_written(tmp_path: Path) -> None:
    (block,) = blocks(section("Robots: ROS 2 bags"), "sh")
    (tmp_path / "runs").mkdir()
    output = run_example(block, "http://127.0.0.1:8000", tmp_path)
    assert "wrote 20 frames on /camera/image_raw to runs/vtest-bag" in output
    assert "20 frames of /camera/image_raw" in output and "written to runs/vtest-facing" in output
    assert list((tmp_path / "runs" / "vtest-facing").glob("*.mcap"))
