"""A stream's scheduler, frame by frame, from given timings: no socket, no clock, no load.

The timings handed to ``done`` stand in for the clock: what each frame's detection and landmarks
cost is what the test says, so the plans that follow are fixed."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from facing.service.frames.scheduling import Detection, FramePlan, StreamScheduler, strip_count


def run(scheduler: StreamScheduler, detect_ms: float, frames: int, has_tracks: bool = True, landmarks_ms: float = 0.0) -> list[FramePlan]:
    """``frames`` frames through the scheduler, each detection costing ``detect_ms`` for the whole
    frame (a strip its share of the width), each person read ``landmarks_ms``."""
    plans = []
    for _ in range(frames):
        plan = scheduler.plan(has_tracks)
        scheduler.begin(plan)
        plans.append(plan)
        fraction = 1.0 / plan.strip_count if plan.detection is Detection.STRIP else 1.0
        detect = 0.0 if plan.detection is Detection.TRACKS else detect_ms * fraction
        read = plan.landmark_people
        timings = {
            "decode": 3.0,
            "detect": detect,
            "classify": 2.0,
            "landmarks": landmarks_ms * read,
            "total": 5.0 + detect + landmarks_ms * read,
        }
        scheduler.done(plan, timings, read, fraction)
    return plans


def labels(plans: list[FramePlan]) -> list[str]:
    return [plan.label for plan in plans]


def test_a_frame_without_tracks_is_detected_whole() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=True, landmark_people=0, detect_every=5)
    assert labels(run(scheduler, 400.0, 3, has_tracks=False)) == ["full", "full", "full"]


def test_detect_every_n_detects_the_whole_of_every_nth_frame() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=True, landmark_people=0, detect_every=3)
    first = run(scheduler, 20.0, 1, has_tracks=False)
    assert labels(first + run(scheduler, 20.0, 6)) == ["full", "none", "none", "full", "none", "none", "full"]


def test_a_cheap_detection_runs_on_every_whole_frame() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=True, landmark_people=0)
    assert set(labels(run(scheduler, 70.0, 10))) == {"full"}  # 70 ms is within half the budget


def test_a_costly_area_detector_searches_strips_in_turn() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=True, landmark_people=0)
    plans = run(scheduler, 200.0, 8)  # 200 ms a whole frame: 3 strips of 75 ms's half budget
    assert labels(plans) == ["full", "strip 1/3", "strip 2/3", "strip 3/3", "strip 1/3", "strip 2/3", "strip 3/3", "strip 1/3"]
    strip_costs = [round(plan.detect_ms, 6) for plan in plans[1:]]
    assert set(strip_costs) == {round(200.0 / 3, 6)}  # each strip expected at its third of the frame
    assert round(scheduler.full_frame_ms, 6) == 200.0  # a strip's cost scaled up to the whole frame


def test_a_costly_network_detects_the_whole_frame_every_few_frames_instead_of_strips() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=False, landmark_people=0)
    # A strip costs a network what the whole frame does: the tracks carry the frames between.
    assert labels(run(scheduler, 200.0, 7)) == ["full", "none", "none", "full", "none", "none", "full"]


def test_when_detection_gets_cheaper_strips_give_way_to_whole_frames() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=True, landmark_people=0)
    run(scheduler, 200.0, 4)
    assert labels(run(scheduler, 30.0, 3)) == ["strip 1/3", "full", "full"]  # one strip measures the cheaper frame


def test_asking_for_a_plan_changes_nothing() -> None:
    scheduler = StreamScheduler(budget_ms=150.0, cost_follows_area=True, landmark_people=3)
    run(scheduler, 200.0, 2)
    assert scheduler.plan(True) == scheduler.plan(True)


def test_the_landmark_share_shrinks_as_detection_takes_more_of_the_budget() -> None:
    roomy = StreamScheduler(budget_ms=150.0, cost_follows_area=False, landmark_people=6)
    tight = StreamScheduler(budget_ms=150.0, cost_follows_area=False, landmark_people=6)
    roomy_plans, tight_plans = run(roomy, 10.0, 6, landmarks_ms=10.0), run(tight, 60.0, 6, landmarks_ms=10.0)
    assert roomy_plans[0].landmark_people == tight_plans[0].landmark_people == 6  # before any cost is known, everyone
    assert roomy_plans[-1].landmark_people > tight_plans[-1].landmark_people >= 1
    assert [plan.turn for plan in roomy_plans] == list(range(6))


def test_without_a_landmark_pass_nobody_gets_landmarks() -> None:
    assert {plan.landmark_people for plan in run(StreamScheduler(150.0, True, 0), 30.0, 4)} == {0}


@given(
    costs=st.lists(st.floats(0.0, 1000.0), min_size=1, max_size=40),
    budget_ms=st.floats(10.0, 500.0),
    cost_follows_area=st.booleans(),
    detect_every=st.one_of(st.none(), st.integers(1, 6)),
)
def test_no_stream_goes_longer_without_detection_than_its_mode_allows(
    costs: list[float], budget_ms: float, cost_follows_area: bool, detect_every: int | None
) -> None:
    scheduler = StreamScheduler(budget_ms, cost_follows_area, landmark_people=2, detect_every=detect_every)
    plans = [plan for cost in costs for plan in run(scheduler, cost, 1)]
    longest = max((len(run_) for run_ in "".join("t" if p.detection is Detection.TRACKS else "d" for p in plans).split("d")), default=0)
    assert longest <= (detect_every - 1 if detect_every is not None else 2)  # at most 3 strips' worth of frames
    assert all(0 <= plan.strip_index < plan.strip_count <= 3 for plan in plans)
    assert all(plan.landmark_people <= 2 for plan in plans)


def test_strips_are_needed_only_past_half_the_budget() -> None:
    assert strip_count(60.0, 150.0) == 1
    assert strip_count(110.0, 150.0) == 2
    assert strip_count(400.0, 150.0) == 3  # never more than three
