"""A stream's frames with no socket: real vtest.avi frames through the default runtime, as the
WebSocket session and the ROS bag command both run them."""

from __future__ import annotations

from pathlib import Path

from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.frames.scheduling import Detection
from facing.service.frames.stream import StreamFrames
from facing.service.robots.camera_bag import video_frames


def test_frames_keep_their_tracks_and_follow_the_plan(video_path: Path) -> None:
    frames = StreamFrames(Networks.load(load_settings([])), budget_ms=150.0)
    frames.scheduler.detect_every = 2  # the whole frame every second frame, the tracks carried between
    answers = [frames.process(rgb, when) for when, rgb in video_frames(video_path, 4)]
    assert [a.plan.detection for a in answers] == [Detection.FULL, Detection.TRACKS, Detection.FULL, Detection.TRACKS]
    assert all(a.persons for a in answers) and answers[0].width == 768
    first_ids = {p.track.track_id for p in answers[0].persons}
    assert first_ids & {p.track.track_id for p in answers[-1].persons}  # the same people, the same tracks
    assert answers[1].timings_ms["detect"] == 0.0 and answers[0].timings_ms["detect"] > 0
    assert [a.plan.turn for a in answers] == [0, 1, 2, 3]
