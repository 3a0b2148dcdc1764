"""The ROS bag command's speed on a bag of vtest.avi frames (``python -m facing.bench --only bag``):
frames per second through ``facing.service.robots.bag``, raw and JPEG frames, MCAP and sqlite3,
beside the same frames through a real server's stream, each sent once the one before is answered."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any, Literal

import cv2

from facing.bench.serving import start_server, stream_lockstep
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.robots.bag import run_bag
from facing.service.robots.camera_bag import video_frames, write_camera_bag

FRAMES = 60


def bench_bags(frames: int = FRAMES) -> list[dict[str, Any]]:
    """Each bag through one set of networks, loaded and warmed up once, so that the frames are timed and not
    the models' loading (the stream beside it is a warm server's too)."""
    rows: list[dict[str, Any]] = []
    networks = Networks.load(load_settings([]))
    networks.warm_up()
    with tempfile.TemporaryDirectory() as work:
        # Then the first bag one frame at a time (stream.pipeline false) and in two stages again, twice in turn, so that
        # the shared machine's drifts fall on both alike.
        storages: tuple[Literal["mcap", "sqlite3"], ...] = ("mcap", "sqlite3")
        runs = [(storage, compressed, True) for storage in storages for compressed in (False, True)]
        runs += [("mcap", False, False), ("mcap", False, True), ("mcap", False, False)]
        for storage, compressed, pipelined in runs:
            source = Path(work) / f"in-{storage}-{compressed}"
            if not source.exists():
                write_camera_bag(source, video_frames(pets.default_video_path(), frames), compressed=compressed, storage=storage)
            started = time.perf_counter()
            done = run_bag(
                source,
                Path(work) / f"out-{storage}-{compressed}-{pipelined}-{len(rows)}",
                progress=False,
                networks=networks,
                service_args=[] if pipelined else ["--stream.pipeline", "false"],
            )
            seconds = time.perf_counter() - started
            kind = "JPEG (CompressedImage)" if compressed else "rgb8 (Image)"
            rows.append(
                {
                    "run": f"bag: {frames} vtest.avi frames, 768×576, {kind}, {storage}"
                    + ("" if pipelined else ", one frame at a time (--stream.pipeline false)"),
                    "frames": done.frames,
                    "persons": done.persons,
                    "fps": round(done.frames / seconds, 2),
                }
            )
            print(rows[-1])
    rows += bench_stream_beside(frames)
    return rows


def bench_stream_beside(frames: int) -> list[dict[str, Any]]:
    """The same frames as JPEG through a real server's stream, lock-step: as it schedules them by
    default (its 150 ms budget: strips, landmarks as the budget allows), and detecting every frame whole."""
    jpegs = [
        cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()
        for _, rgb in video_frames(pets.default_video_path(), frames)
    ]
    process, url = start_server()
    rows = []
    try:
        stream_lockstep(url, jpegs[:5])  # warm the server's first-call costs away
        for label, config in (
            ("stream: the same frames (JPEG), each sent once the one before is answered, as the stream schedules them", None),
            ("stream: the same, detecting every frame whole (detect_every 1)", {"detect_every": 1}),
        ):
            rows.append({"run": label, **stream_lockstep(url, jpegs, config)})
            print(rows[-1])
    finally:
        process.terminate()
        process.wait(timeout=30)
    return rows
