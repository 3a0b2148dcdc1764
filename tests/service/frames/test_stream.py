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


def test_a_stream_s_view_is_said_by_its_frames_so_far(video_path: Path) -> None:
    """V3 on real PETS frames, every frame detected: the estimate's evidence is every person the
    detector found in the frames so far, and it says PETS's 7 m camera looks down; each frame alone
    (the default) reads the first frames at eye level."""
    settings = load_settings(["--landmarks.view-frames", "150"])
    frames = StreamFrames(Networks.load(settings), budget_ms=150.0)
    frames.scheduler.detect_every = 1
    answers = [frames.process(rgb, when) for when, rgb in video_frames(video_path, 12)]
    estimated = [(n, a.view) for n, a in enumerate(answers) if a.view.source == "estimated"]
    assert estimated and estimated[-1][0] == len(answers) - 1
    for n, view in estimated:
        assert view.frames == n + 1 and view.people == sum(len(a.persons) for a in answers[: n + 1])
        assert view.elevated and view.camera_height_m is not None and view.camera_height_m > 2.5
    assert frames.view_evidence is not None and frames.view_evidence.frames == len(answers)
    alone = StreamFrames(Networks.load(load_settings([])), budget_ms=150.0)
    assert alone.view_evidence is None
