"""A stream's frames with no socket: real vtest.avi frames through the default runtime, as the
WebSocket session and the ROS bag command both run them."""

from __future__ import annotations

from pathlib import Path

from facing.service.robots.camera_bag import video_frames
from facing.service.serving.runtime import build_runtime
from facing.service.serving.scheduling import Detection
from facing.service.serving.settings import load_settings
from facing.service.serving.stream_frames import StreamFrames


def test_frames_keep_their_tracks_and_follow_the_plan(video_path: Path) -> None:
    frames = StreamFrames(build_runtime(load_settings([])))
    frames.scheduler.detect_every = 2  # the whole frame every second frame, the tracks carried between
    answers = [frames.process(rgb, when) for when, rgb in video_frames(video_path, 4)]
    assert [a.plan.detection for a in answers] == [Detection.FULL, Detection.TRACKS, Detection.FULL, Detection.TRACKS]
    assert all(a.persons for a in answers) and answers[0].image.width == 768
    first_ids = {p.track_id for p in answers[0].persons}
    assert first_ids & {p.track_id for p in answers[-1].persons}  # the same people, the same tracks
    assert answers[1].timings_ms["detect"] == 0.0 and answers[0].timings_ms["detect"] > 0
    assert [a.plan.turn for a in answers] == [0, 1, 2, 3]
