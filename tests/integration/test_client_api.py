"""The Python client against a real server on loopback."""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from PIL import Image

from facing.client import FacingClient, FacingClientError, Person
from tests.frames import FRAME as FRAME_FIRST
from tests.frames import encode, frame_rgb, gt_boxes
from tests.integration.conftest import running_server

pytestmark = pytest.mark.slow


def test_the_client_classifies_a_frame_with_and_without_boxes(server_url: str) -> None:
    jpeg = encode(frame_rgb())
    with FacingClient(server_url) as client:
        assert client.is_ready()
        detected = client.classify_frame(jpeg)
        assert detected.width == 768 and len(detected.persons) > 0
        boxes = gt_boxes()[:2].tolist()
        given = client.classify_frame(jpeg, boxes=boxes)
        assert [list(p.box) for p in given.persons] == [[round(v, 2) for v in b] for b in boxes]
        assert all(0 <= p.orientation.class_ < 8 for p in given.persons)
        assert all("landmarks" in p.orientation.sources for p in given.persons)  # the default route reads them all
        hurried = client.classify_frame(jpeg, boxes=boxes, budget_ms=0.001)  # spent at once: the tallest alone
        assert ["landmarks" in p.orientation.sources for p in hurried.persons].count(True) == 1


def test_a_persons_sighting_plans_as_what_the_robot_saw_and_offers_a_second_look(server_url: str) -> None:
    camera = {"fx": 700.0, "fy": 700.0, "cx": 384.0, "cy": 288.0, "height_m": 6.0, "pitch_rad": 0.6}
    robot = {"x": 1.0, "y": -2.0, "yaw": 0.5}
    with FacingClient(server_url) as client:
        frame = client.classify_frame(encode(frame_rgb()), boxes=gt_boxes()[:1].tolist(), camera=camera, robot=robot)
        person = frame.persons[0]
        sighting = person.sighting(robot)
        fused = client.plan(None, robot, sightings=[sighting])
        # One sighting fuses to what the robot saw: its continuous θ from that pose.
        seen = client.plan({"x": sighting["x"], "y": sighting["y"], "continuous_deg": person.orientation.continuous_deg}, robot)
        assert fused.facing_yaw == pytest.approx(seen.facing_yaw, abs=1e-3)
        assert fused.person is not None and fused.person["x"] == pytest.approx(sighting["x"], abs=1e-3)
        # The frame's own goal, planned in the service from the same look, is the plan's.
        assert person.goal is not None and fused.goal is not None
        assert (fused.goal.x, fused.goal.y) == pytest.approx((person.goal.x, person.goal.y), abs=0.02)
        look = fused.second_look
        assert look is not None and person.second_look is not None
        assert (look.x, look.y) == pytest.approx((person.second_look.x, person.second_look.y), abs=0.02)
        assert math.hypot(look.x - sighting["x"], look.y - sighting["y"]) == pytest.approx(
            math.hypot(robot["x"] - sighting["x"], robot["y"] - sighting["y"]), abs=1e-3
        )
        twice = client.plan(None, look.as_robot(), sightings=[sighting, {**sighting, "robot": look.as_robot()}])
        assert twice.goal is not None
    without_position = Person(person.box, person.score, person.orientation)
    with pytest.raises(ValueError, match="camera"):
        without_position.sighting(robot)


def test_the_client_reads_files(server_url: str, tmp_path: object) -> None:
    from pathlib import Path

    path = Path(str(tmp_path)) / "frame.png"
    path.write_bytes(encode(frame_rgb(), "PNG"))
    with FacingClient(server_url) as client:
        assert client.classify_frame(path, boxes=[[377, 180, 26, 79]]).persons[0].score is None


def test_refusals_carry_the_servers_code(server_url: str) -> None:
    with FacingClient(server_url) as client, pytest.raises(FacingClientError) as info:
        client.classify_frame(b"\xff\xd8\xffnot really a jpeg")
    assert info.value.status == 400 and info.value.code == "invalid_image"


def test_an_unreachable_server_is_a_clear_error() -> None:
    with FacingClient("http://127.0.0.1:9", timeout_s=2) as client:
        assert not client.is_ready()
        with pytest.raises(FacingClientError, match="cannot reach"):
            client.classify_frame(b"\x89PNG\r\n\x1a\n")


def test_the_async_client_does_frames_crops_and_plans(server_url: str) -> None:
    import asyncio

    from facing.client import AsyncFacingClient

    jpeg = encode(frame_rgb())
    crop = encode(frame_rgb()[180:260, 370:410])

    async def go() -> None:
        async with AsyncFacingClient(server_url) as client:
            assert await client.is_ready()
            frame, crops = await asyncio.gather(client.classify_frame(jpeg), client.classify_crops([crop, crop]))
            assert frame.persons and len(crops) == 2 and crops[0] == crops[1]
            boxes = gt_boxes()[:2].tolist()
            hurried = await client.classify_frame(jpeg, boxes=boxes, budget_ms=0.001)
            assert ["landmarks" in p.orientation.sources for p in hurried.persons].count(True) == 1
            plan = await client.plan({"x": 2.0, "y": 0.0, "facing_yaw": 0.0}, {"x": 0.0, "y": 0.0, "yaw": 0.0})
            assert plan.goal is not None and plan.goal.observed_class == 0 and len(plan.candidates) == 64

    asyncio.run(go())


def test_the_stream_client_gets_tracked_results(server_url: str) -> None:
    from facing.client import FacingStream

    with FacingStream(server_url) as stream:
        assert stream.configure(budget_ms=500)["budget_ms"] == 500
        for i in range(3):
            stream.send_frame(encode(frame_rgb(FRAME_FIRST + i)), frame_id=100 + i, timestamp=i / 7)
            time.sleep(0.5)
        results = list(stream.results(timeout_s=3))
    assert [r.frame_id for r in results] == [100, 101, 102]
    assert all(p.track_id is not None and p.fused_deg is not None for r in results for p in r.persons)


def test_the_stream_client_says_when_the_key_is_wrong(guarded_server: str) -> None:
    from facing.client import FacingStream, StreamClosed

    with FacingStream(guarded_server, api_key="wrong") as stream, pytest.raises(StreamClosed) as closed:
        list(stream.results(timeout_s=3))
    assert closed.value.close_code == 1008 and str(closed.value).startswith("the stream closed with 1008 (the server needs an API key)")


@pytest.fixture(scope="module")
def small_limit_server() -> Iterator[str]:
    """A server that takes messages of at most 20 kB: a 768 × 576 JPEG (60–100 kB) is over it."""
    with running_server([], env={"FACING_LIMITS__MAX_REQUEST_BYTES": "20000"}) as url:
        yield url


def said_over_the_limit(closed: Exception) -> None:
    """The server's close, 1009 with its reason; or where TCP reset the socket before the close
    frame was read (tests/integration/test_stream_protocol.py says why), the likely cause."""
    text = str(closed)
    over_the_limit = "the stream closed with 1009 (a message was over the server's size limit, max_request_bytes): frame with"
    assert over_the_limit in text or "the stream's connection was lost without a close frame" in text, text


def test_the_stream_client_says_the_server_closed_for_an_oversize_message(small_limit_server: str) -> None:
    from facing.client import FacingStream, StreamClosed

    with pytest.raises(StreamClosed) as closed, FacingStream(small_limit_server) as stream:
        stream.send_frame(b"\xff\xd8" + b"\0" * 200_000)
        list(stream.results(timeout_s=10))
        stream.send_frame(encode(frame_rgb()))  # if results() ended quietly, this send fails
    assert closed.value.close_code in (1009, None)
    said_over_the_limit(closed.value)


def test_the_async_stream_client_says_the_server_closed_for_an_oversize_message(small_limit_server: str) -> None:
    from facing.client import AsyncFacingStream, StreamClosed

    async def oversize() -> None:
        async with AsyncFacingStream(small_limit_server) as stream:
            await stream.send_frame(b"\xff\xd8" + b"\0" * 200_000)
            async for _ in stream:
                pass
            await stream.send_frame(encode(frame_rgb()))

    with pytest.raises(StreamClosed) as closed:
        asyncio.run(oversize())
    said_over_the_limit(closed.value)


def test_the_cli_says_the_server_closed_the_stream_without_a_traceback(small_limit_server: str, video_path: Path) -> None:
    result = run_cli("--server", small_limit_server, "stream", str(video_path), "--max-frames", "5")
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr[-2000:]
    said_over_the_limit(Exception(result.stderr.strip().splitlines()[-1]))
    assert result.stderr.strip().splitlines()[-1].startswith("facing-client: the stream")


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "facing.client", *args], capture_output=True, text=True, timeout=300)


def test_the_cli_classifies_an_image_and_draws_it(server_url: str, tmp_path: Path) -> None:
    image = tmp_path / "frame.jpg"
    image.write_bytes(encode(frame_rgb()))
    result = run_cli("--server", server_url, "image", str(image), "--annotate", str(tmp_path / "drawn.jpg"))
    assert result.returncode == 0, result.stderr
    answer = json.loads(result.stdout)
    assert (answer["image"]["width"], answer["image"]["height"]) == (768, 576) and answer["persons"]
    assert answer["image"]["view"]["source"] == "estimated" and answer["image"]["view"]["elevated"]  # PETS's people, 7 m below
    # Exactly the server's JSON (a user once saw class_index where the server says class).
    served = httpx.post(f"{server_url}/v1/frames", content=image.read_bytes(), headers={"Content-Type": "image/jpeg"}, timeout=60).json()
    assert {k: v for k, v in answer.items() if k != "timings_ms"} == {k: v for k, v in served.items() if k != "timings_ms"}
    drawn = np.asarray(Image.open(tmp_path / "drawn.jpg"))
    assert drawn.shape == (576, 768, 3) and np.abs(drawn.astype(int) - frame_rgb().astype(int)).mean() > 0.1


@pytest.mark.parametrize("suffix", [".webm", ".mp4"])
def test_the_cli_streams_a_video_into_an_annotated_video(server_url: str, tmp_path: Path, video_path: Path, suffix: str) -> None:
    out = tmp_path / f"annotated{suffix}"
    result = run_cli("--server", server_url, "stream", str(video_path), "--max-frames", "14", "--out", str(out))
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["frames_sent"] == 14 and summary["answered"] >= 5
    # It says that it writes the video, with progress, and OpenCV's note on WebM's tag is held back.
    assert f"writing {out} (14 frames" in result.stderr and "writing: 100%" in result.stderr and f"wrote {out}: 14 frames" in result.stderr
    assert "is not supported with codec id" not in result.stderr and "fallback to use tag" not in result.stderr
    if suffix == ".webm":  # EBML, the container browsers play (tests/e2e plays one in Chromium)
        assert out.read_bytes()[:4] == b"\x1a\x45\xdf\xa3" and b"webm" in out.read_bytes()[:64]
    capture = cv2.VideoCapture(str(out))
    frames = 0
    while capture.read()[0]:
        frames += 1
    capture.release()
    assert frames == 14


def test_the_cli_says_what_is_wrong(server_url: str, guarded_server: str, tmp_path: Path) -> None:
    missing = run_cli("--server", server_url, "image", str(tmp_path / "nope.jpg"))
    assert missing.returncode == 2 and "not a readable image" in missing.stderr
    image = tmp_path / "frame.jpg"
    image.write_bytes(encode(frame_rgb()))
    unreachable = run_cli("--server", "http://127.0.0.1:9", "image", str(image))
    assert unreachable.returncode == 1 and "cannot reach" in unreachable.stderr
    refused = run_cli("--server", guarded_server, "--api-key", "wrong", "image", str(image))
    assert refused.returncode == 1 and "unauthorized" in refused.stderr
    allowed = run_cli("--server", guarded_server, "--api-key", "s3cret", "image", str(image))
    assert allowed.returncode == 0, allowed.stderr
    no_source = run_cli("--server", server_url, "stream")
    assert no_source.returncode == 2 and "video file or --camera" in no_source.stderr


def test_the_cli_takes_the_server_after_the_subcommand_too(server_url: str, guarded_server: str, tmp_path: Path) -> None:
    image = tmp_path / "frame.jpg"
    image.write_bytes(encode(frame_rgb()))
    after = run_cli("image", str(image), "--server", server_url)
    assert after.returncode == 0, after.stderr
    assert json.loads(after.stdout)["persons"]
    keyed = run_cli("image", str(image), "--server", guarded_server, "--api-key", "s3cret")
    assert keyed.returncode == 0, keyed.stderr
    # Given both before and after the subcommand, the one after wins.
    assert run_cli("--server", "http://127.0.0.1:9", "image", str(image), "--server", server_url).returncode == 0
