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
    detector found in the frames so far, and it says PETS's 7 m camera looks down; with each frame
    alone (V2) the stream keeps no evidence."""
    frames = StreamFrames(Networks.load(load_settings([])), budget_ms=150.0)  # V3 is the default
    frames.scheduler.detect_every = 1
    answers = [frames.process(rgb, when) for when, rgb in video_frames(video_path, 12)]
    estimated = [(n, a.view) for n, a in enumerate(answers) if a.view.source == "estimated"]
    assert estimated and estimated[-1][0] == len(answers) - 1
    for n, view in estimated:
        assert view.frames == n + 1 and view.people == sum(len(a.persons) for a in answers[: n + 1])
        assert view.elevated and view.camera_height_m is not None and view.camera_height_m > 2.5
    assert frames.view_evidence is not None and frames.view_evidence.frames == len(answers)
    alone = StreamFrames(Networks.load(load_settings(["--landmarks.view-frames", "1"])), budget_ms=150.0)
    assert alone.view_evidence is None


def test_the_next_frame_detected_while_the_one_before_finishes_answers_as_one_at_a_time(video_path: Path) -> None:
    """The two-stage pipeline: frame n + 1's ``detect`` on another thread while frame n's ``finish``
    runs gives what ``process`` gives frame by frame: the same people, orientations and tracks."""
    from concurrent.futures import ThreadPoolExecutor

    images = list(video_frames(video_path, 5))
    settings = load_settings([])
    networks = Networks.load(settings)

    def stream() -> StreamFrames:
        frames = StreamFrames(networks, budget_ms=1000.0)
        frames.scheduler.detect_every = 1  # every frame detected whole: the plans do not hang on timings
        return frames

    one_at_a_time = stream()
    expected = [one_at_a_time.process(rgb, when) for when, rgb in images]
    pipelined = stream()
    answers = []
    with ThreadPoolExecutor(max_workers=1) as first_stage:
        detected = pipelined.detect(images[0][1], images[0][0])
        for when, rgb in images[1:]:
            following = first_stage.submit(pipelined.detect, rgb, when)
            answers.append(pipelined.finish(detected))
            detected = following.result()
        answers.append(pipelined.finish(detected))

    def seen(answer: object) -> list[tuple[object, ...]]:
        return [(p.seen.person.box, p.seen.person.orientation.class_, p.track.track_id) for p in answer.persons]  # type: ignore[attr-defined]

    assert [seen(a) for a in answers] == [seen(a) for a in expected]
    assert [a.plan.turn for a in answers] == list(range(5))


def test_a_frame_planned_to_carry_tracks_that_a_clock_jump_forgot_is_detected_whole(video_path: Path) -> None:
    frames = StreamFrames(Networks.load(load_settings([])), budget_ms=150.0)
    frames.scheduler.detect_every = 5  # the tracks carried for four frames after each detection
    (when, first), (_, second) = list(video_frames(video_path, 2))
    assert frames.process(first, when).persons
    jumped = frames.process(second, when + 3600.0)  # an hour on: every track forgotten
    assert jumped.plan.detection is Detection.FULL and jumped.plan.detected  # planned to carry tracks; the answer says what ran
    assert len(jumped.persons) >= 3 and jumped.timings_ms["detect"] > 0
    assert all(p.seen.person.score is not None for p in jumped.persons)  # found by the detector, not carried


def test_a_frame_s_own_camera_places_its_people_and_leaves_the_stream_s_as_it_was(video_path: Path) -> None:
    """A robot's frames bring the camera tf gave at their stamps: with two frames in hand (the
    second detected before the first finishes), each is placed with its own, and the stream's
    configured camera (none) stays."""
    from facing.core.geometry import CameraModel

    high = CameraModel(fx=800.0, fy=800.0, cx=384.0, cy=288.0, height_m=7.0, pitch_rad=0.6)
    low = high.model_copy(update={"height_m": 5.0})
    frames = StreamFrames(Networks.load(load_settings([])), budget_ms=1000.0)
    frames.scheduler.detect_every = 1
    (t0, first), (t1, second) = list(video_frames(video_path, 2))
    detected_first = frames.detect(first, t0, camera=high)
    detected_second = frames.detect(second, t1, camera=low)
    answer_first, answer_second = frames.finish(detected_first), frames.finish(detected_second)
    assert answer_first.camera == high and answer_second.camera == low and frames.camera is None
    ranges = [[p.seen.position.range_m for p in a.persons if p.seen.position] for a in (answer_first, answer_second)]
    assert ranges[0] and ranges[1] and max(ranges[1]) < max(ranges[0])  # a lower camera puts the same people nearer
    assert frames.finish(frames.detect(first, t1 + 0.2)).camera is None  # a frame without one: the stream's
