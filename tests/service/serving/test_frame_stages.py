"""The WebSocket stream's two stages (``serving.stream.FrameStages``) with a second stage slower
than the first: when the first takes its next frame (``stream.handoff``)."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest

from facing.service.serving.stream import FrameStages


class Waiting:
    """Frames 0 … n − 1 waiting in turn, and how many were answered when each was taken."""

    def __init__(self, count: int, answered: list[int]) -> None:
        self.left = list(range(count))
        self.answered = answered
        self.answered_when_taken: list[int] = []

    def take(self) -> int | None:
        if not self.left:
            return None
        self.answered_when_taken.append(len(self.answered))
        return self.left.pop(0)


class SlowSecondStage:
    async def detect(self, frame: int) -> int:
        return frame

    async def finish(self, frame: int, detected: Any) -> int:
        await asyncio.sleep(0.03)
        return frame


async def stream(take_late: bool, count: int = 6) -> tuple[list[int], list[int]]:
    answered: list[int] = []
    waiting = Waiting(count, answered)
    wake = asyncio.Event()

    async def deliver(frame: Any, answer: Any) -> None:
        answered.append(frame)

    stages = FrameStages(SlowSecondStage(), waiting, wake, True, deliver, take_late)  # type: ignore[arg-type]

    async def keep_waking() -> None:  # a camera faster than the second stage: a frame always waits
        while len(answered) < count:
            wake.set()
            await asyncio.sleep(0.001)

    tasks = [asyncio.create_task(t) for t in (stages.detect_frames(), stages.finish_frames())]
    await keep_waking()
    for task in tasks:
        task.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    return answered, waiting.answered_when_taken


@pytest.mark.parametrize("take_late", [False, True])
def test_answers_keep_the_frames_order(take_late: bool) -> None:
    answered, _ = asyncio.run(stream(take_late))
    assert answered == list(range(6))


def test_taking_late_takes_frame_n_only_once_frame_n_minus_2_is_answered() -> None:
    """P2: at most two frames in hand, so the frame detected is the newest there is."""
    _, late = asyncio.run(stream(take_late=True))
    assert all(answered >= n - 1 for n, answered in enumerate(late)), late
    _, ahead = asyncio.run(stream(take_late=False))  # P, as landed: one more detected ahead, to wait
    assert any(answered < n - 1 for n, answered in enumerate(ahead)), ahead
