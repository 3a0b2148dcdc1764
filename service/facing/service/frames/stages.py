"""A threaded stream's two stages on two cores: the ROS node and the bag command detect the next
frame while the frame before is finished (its landmarks, fusion and tracks), as the WebSocket
stream does with its tasks (``serving.stream.FrameStages``).

The first stage runs in the caller's thread, the second in one worker thread, so frames finish
in the order they were detected. The hand-off holds one frame, so at most three are in hand
(finishing, handed off, detecting); with ``take_late`` the first stage takes its next frame only
once the second has taken the one before, so at most two are (``stream.handoff``: P and P2 in
docs/variants.md, where P, taking ahead, was chosen). A failure of the first stage is handed on and
answered in its turn; a failure of the second stops the run and is raised in the caller's thread
once the frame in hand is done.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable
from typing import Generic, TypeVar

Item = TypeVar("Item")
Detected = TypeVar("Detected")


class _Done:
    """The end of the items, handed on after the last."""


def attempted(detect: Callable[[Item], Detected], item: Item) -> Detected | Exception:
    """``detect(item)``, or the exception it raised: a frame's failure is answered, not raised."""
    try:
        return detect(item)
    except Exception as exc:
        return exc


class TwoStages(Generic[Item, Detected]):
    """``detect`` each item, then ``finish`` it with what ``detect`` gave (or the exception it
    raised); ``pipelined``: the next item's ``detect`` runs while the item before is in ``finish``;
    ``take_late``: the next item is taken only once ``finish`` has taken the one before."""

    def __init__(
        self,
        detect: Callable[[Item], Detected],
        finish: Callable[[Item, Detected | Exception], None],
        pipelined: bool = True,
        take_late: bool = False,
    ) -> None:
        self.detect, self.finish, self.pipelined, self.take_late = detect, finish, pipelined, take_late

    def run(self, items: Iterable[Item]) -> None:
        if not self.pipelined:
            for item in items:
                self.finish(item, attempted(self.detect, item))
            return
        handoff: queue.Queue[tuple[Item, Detected | Exception] | _Done] = queue.Queue(maxsize=1)
        failures: list[BaseException] = []

        def finishing() -> None:
            while not isinstance(taken := handoff.get(), _Done):
                handoff.task_done()  # taken: a first stage that takes late may take its next frame
                if not failures:  # after a failure the rest are only drained, so the caller is never blocked
                    try:
                        self.finish(*taken)
                    except BaseException as exc:
                        failures.append(exc)

        worker = threading.Thread(target=finishing, name="finish-frames", daemon=True)
        worker.start()
        try:
            for item in items:
                if failures:
                    break
                handoff.put((item, attempted(self.detect, item)))
                if self.take_late:
                    handoff.join()  # until the second stage has taken it
        finally:
            handoff.put(_Done())
            worker.join()
        if failures:
            raise failures[0]
