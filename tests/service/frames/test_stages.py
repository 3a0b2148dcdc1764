"""The threaded streams' two stages (``frames.stages``): the ROS node's and the bag command's."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from facing.core.errors import FacingError
from facing.service.frames.stages import TwoStages


class Broken(FacingError):
    code = "broken"


def test_the_next_item_is_detected_while_the_one_before_finishes() -> None:
    """Item 1's finish waits until item 2's detect has begun: only a pipeline gets past it."""
    second_detecting = threading.Event()
    finished: list[tuple[int, bool]] = []

    def detect(item: int) -> int:
        if item == 2:
            second_detecting.set()
        return item * 10

    def finish(item: int, detected: int | Exception) -> None:
        finished.append((item, second_detecting.wait(timeout=5.0) if item == 1 else True))
        assert detected == item * 10

    TwoStages(detect, finish).run([1, 2, 3])
    assert finished == [(1, True), (2, True), (3, True)]


def test_one_at_a_time_detects_after_the_one_before_finished() -> None:
    events: list[str] = []
    TwoStages(lambda i: events.append(f"detect {i}"), lambda i, _: events.append(f"finish {i}"), pipelined=False).run([1, 2])
    assert events == ["detect 1", "finish 1", "detect 2", "finish 2"]


@pytest.mark.parametrize("pipelined", [True, False])
def test_answers_come_in_order_and_a_first_stage_failure_in_its_turn(pipelined: bool) -> None:
    def detect(item: int) -> int:
        if item == 3:
            raise Broken("frame 3 does not decode")
        return item

    finished: list[object] = []
    TwoStages(detect, lambda item, got: finished.append((item, str(got))), pipelined).run(range(1, 7))
    assert finished == [(1, "1"), (2, "2"), (3, "frame 3 does not decode"), (4, "4"), (5, "5"), (6, "6")]


@pytest.mark.parametrize("pipelined", [True, False])
def test_a_second_stage_failure_stops_the_run_and_is_raised_in_the_caller(pipelined: bool) -> None:
    detected: list[int] = []
    finished: list[int] = []

    def finish(item: int, got: int | Exception) -> None:
        if item == 2:
            raise Broken("the output bag is full")
        finished.append(item)

    def items() -> object:
        for n in range(1, 100):
            detected.append(n)
            yield n

    with pytest.raises(Broken, match="the output bag is full"):
        TwoStages(lambda item: item, finish, pipelined).run(items())  # type: ignore[arg-type]
    assert finished == [1]
    assert len(detected) <= 4  # the run stopped at once, not after every item


@pytest.mark.parametrize("take_late", [True, False])
def test_taking_late_takes_the_next_item_only_once_the_one_before_is_handed_on(take_late: bool) -> None:
    """A slow second stage: taking late, the first takes item n only after item n − 2 is finished,
    so at most two are in hand; taking ahead (the default), it runs one further ahead."""
    finished: list[int] = []
    finished_when_taken: list[int] = []

    def items() -> Iterator[int]:
        for n in range(6):
            finished_when_taken.append(len(finished))
            yield n

    def finish(item: int, got: int | Exception) -> None:
        time.sleep(0.05)
        finished.append(item)

    TwoStages(lambda item: item, finish, take_late=take_late).run(items())
    assert finished == list(range(6))
    late = all(done >= n - 1 for n, done in enumerate(finished_when_taken))
    assert late == take_late, finished_when_taken
