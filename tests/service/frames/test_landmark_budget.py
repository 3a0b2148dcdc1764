"""A stream's landmark share, frame after frame, from given timings: no clock, no server, no load."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from facing.service.frames.scheduling import NEWEST_WEIGHT, LandmarkBudget, landmark_share


def frame(total: float, detect: float, landmarks: float) -> dict[str, float]:
    return {"decode": 4.0, "detect": detect, "classify": 2.0, "landmarks": landmarks, "total": total}


def test_before_any_frame_every_person_is_read() -> None:
    assert LandmarkBudget(people=3).share(budget_ms=40.0, detect_ms=0.0) == 3


def test_a_budget_the_detection_nearly_spends_affords_one_person_a_frame() -> None:
    """The sequence the server's stream test once saw flake on a loaded machine ([1, 2, 1]), fixed."""
    budget = LandmarkBudget(people=2)
    shares = [budget.share(40.0, 0.0)]
    for detect_ms in (28.0, 29.0, 27.0):  # each frame: 6 ms beside detection and landmarks, 12 ms a person
        read = shares[-1]
        budget.note(frame(total=6.0 + detect_ms + 12.0 * read, detect=detect_ms, landmarks=12.0 * read), read)
        shares.append(budget.share(40.0, detect_ms))
    # half of 40 − (6 + ~28) ms is 3 ms: less than a person, so the tallest one in turn
    assert shares == [2, 1, 1, 1]


def test_a_roomier_budget_affords_more_and_never_more_than_asked_for() -> None:
    budget = LandmarkBudget(people=3)
    budget.note(frame(total=70.0, detect=30.0, landmarks=30.0), read=3)  # 10 ms a person, 10 ms beside
    assert budget.share(90.0, 30.0) == 2  # half of 90 − 40 = 25 ms: two people
    assert budget.share(500.0, 30.0) == 3
    assert budget.share(10.0, 30.0) == 1  # over budget already: still one


def test_the_cost_per_person_is_smoothed_so_one_slow_frame_moves_it_little() -> None:
    budget = LandmarkBudget(people=3)
    budget.note(frame(total=50.0, detect=10.0, landmarks=20.0), read=2)
    budget.note(frame(total=130.0, detect=10.0, landmarks=100.0), read=2)  # a frame five times as slow
    assert budget.ms_per_person == (1 - NEWEST_WEIGHT) * 10.0 + NEWEST_WEIGHT * 50.0


def test_a_frame_that_read_nobody_keeps_the_cost_per_person() -> None:
    budget = LandmarkBudget(people=3)
    budget.note(frame(total=50.0, detect=10.0, landmarks=20.0), read=2)
    budget.note({"decode": 4.0, "detect": 0.0, "classify": 2.0, "total": 6.0}, read=0)
    assert budget.ms_per_person == 10.0 and budget.rest_of_frame_ms == 6.0


@given(
    people=st.integers(0, 8),
    budget_ms=st.floats(0.01, 10_000),
    frames=st.lists(st.tuples(st.floats(0, 500), st.floats(0, 500), st.floats(0, 500), st.integers(0, 8)), min_size=1, max_size=12),
    detect_ms=st.floats(0, 500),
)
def test_any_timings_give_a_share_of_at_least_one_and_at_most_the_people(
    people: int, budget_ms: float, frames: list[tuple[float, float, float, int]], detect_ms: float
) -> None:
    budget = LandmarkBudget(people=people)
    for rest, detect, landmarks, read in frames:
        budget.note(frame(total=rest + detect + landmarks, detect=detect, landmarks=landmarks), min(read, people))
        share = budget.share(budget_ms, detect_ms)
        assert share == 0 if people == 0 else 1 <= share <= people


@given(
    budget=st.floats(10.0, 500.0),
    rest=st.floats(0.0, 600.0),
    per_person=st.one_of(st.none(), st.floats(1.0, 200.0)),
    people=st.integers(0, 8),
)
def test_a_streams_landmark_share_fits_half_of_what_the_budget_leaves(
    budget: float, rest: float, per_person: float | None, people: int
) -> None:
    share = landmark_share(budget, rest, per_person, people)
    if people == 0:
        assert share == 0
        return
    assert 1 <= share <= people
    if per_person is None:
        assert share == people  # nothing measured yet: read them all once
    elif share > 1:
        assert share * per_person <= 0.5 * (budget - rest) + 1e-9


def test_the_share_grows_as_the_budget_allows_and_never_leaves_the_tallest_unread() -> None:
    assert landmark_share(150.0, 100.0, 20.0, 3) == 1  # half of 50 ms: one person
    assert landmark_share(150.0, 30.0, 20.0, 3) == 3
    assert landmark_share(150.0, 400.0, 20.0, 3) == 1  # over budget already: still the tallest one
