"""The bag command's people, frame by frame, against what a real server's ``POST /v1/frames``
answers for the same frames: both image message types and both storages."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import httpx
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from facing.service.robots.bag import run_bag
from facing.service.robots.camera_bag import video_frames, write_camera_bag
from tests.frames import encode

pytestmark = pytest.mark.slow
FRAMES = 4


def messages(bag: Path, topic: str) -> list[Any]:
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == topic]


@pytest.mark.parametrize(("compressed", "storage"), [(False, "mcap"), (False, "sqlite3"), (True, "sqlite3"), (True, "mcap")])
def test_the_bags_people_are_what_v1_frames_answers(
    http: httpx.Client, tmp_path: Path, video_path: Path, compressed: bool, storage: str
) -> None:
    frames = list(video_frames(video_path, FRAMES))
    write_camera_bag(tmp_path / "in", frames, compressed=compressed, storage=storage)  # type: ignore[arg-type]
    # Each frame's view read from that frame alone, as /v1/frames reads a still image: a stream's
    # view over its last frames (V3, the bag's default) is the stream's own, not the server's per image.
    run_bag(tmp_path / "in", tmp_path / "out", progress=False, service_args=["--landmarks.view-frames", "1"])
    written = messages(tmp_path / "out", "/facing/persons")
    bagged = messages(tmp_path / "in", "/camera/image_raw/compressed" if compressed else "/camera/image_raw")
    assert len(written) == len(bagged) == FRAMES
    for (_, rgb), sent, image_message in zip(frames, written, bagged):
        # The server is sent what the bag holds: its JPEG as it is, its raw pixels as PNG (lossless).
        image = image_message.data.tobytes() if compressed else encode(rgb, "PNG")
        answer = http.post("/v1/frames", files={"image": ("frame", image)}).raise_for_status().json()
        served = answer["persons"]
        assert [[round(v, 3) for v in (p.box_x, p.box_y, p.box_width, p.box_height)] for p in sent.persons] == [
            [round(v, 3) for v in p["box"]] for p in served
        ]
        assert [p.orientation_class for p in sent.persons] == [p["orientation"]["class"] for p in served]
        assert [round(math.degrees(p.theta), 3) for p in sent.persons] == pytest.approx(
            [p["orientation"]["continuous_deg"] for p in served], abs=1e-3
        )
        assert [list(p.sources) for p in sent.persons] == [p["orientation"]["sources"] for p in served]
