"""The ROS bag command's speed on a bag of vtest.avi frames (``python -m facing.bench --only bag``):
frames per second through ``facing.service.robots.bag``, raw and JPEG frames, MCAP and sqlite3,
beside what the stream table measures over the WebSocket."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from facing.model import pets
from facing.service.robots.bag import run_bag
from facing.service.robots.camera_bag import video_frames, write_camera_bag

FRAMES = 60


def bench_bags(frames: int = FRAMES) -> list[dict[str, Any]]:
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for storage in ("mcap", "sqlite3"):
            for compressed in (False, True):
                source = Path(work) / f"in-{storage}-{compressed}"
                write_camera_bag(source, video_frames(pets.default_video_path(), frames), compressed=compressed, storage=storage)
                started = time.perf_counter()
                done = run_bag(source, Path(work) / f"out-{storage}-{compressed}", progress=False)
                seconds = time.perf_counter() - started
                rows.append(
                    {
                        "bag": f"{frames} vtest.avi frames, 768×576, {'JPEG (CompressedImage)' if compressed else 'rgb8 (Image)'}, {storage}",
                        "frames": done.frames,
                        "persons": done.persons,
                        "fps": round(done.frames / seconds, 2),
                    }
                )
                print(rows[-1])
    return rows
