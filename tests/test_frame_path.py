"""A stream frame's path, as a reader follows it: from the socket's bytes to the stream's answer.

One real frame of vtest.avi, with a camera model and a robot pose (so that the planner runs too),
goes through a real session's ``process`` (what the session runs for each frame it takes off the
socket) with the default networks, and every call into Facing's code is recorded. The path is
then read as a newcomer reads it:

- they follow the calls of the path's own rooms, serving and frames, into whatever those call;
- a call into any other room (perception, tracking, planning, the core) is one visit to the module
  it lands in: what that module does inside is its room's business, not the path's;
- each function is read once: a call to a function read before is not followed again (a loop over
  the people reads its body once);
- a call within one module is no move; a call into another module is a stay there.

The rooms are the modules visited; a return is a stay in a module visited before. Issue 34 asked
for at most 8 rooms and 3 returns; before the frame path had a room of its own, the same reading
gave 27 stays in 18 rooms with 9 returns (docs/architecture.md; the issue, reading by hand, counted 27 in 17 with 10). The wire types are built after
the answer, at the edge (``serving.protocol``), and are not on the path.
"""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

from facing.core.geometry import CameraModel
from facing.service.config.settings import load_settings
from facing.service.frames.stream import StreamChange
from facing.service.perception.imaging import decode_image
from facing.service.planning.planner import Pose2D
from facing.service.serving.http.decoding import Decoder
from facing.service.serving.metrics import Metrics
from facing.service.serving.runtime import build_runtime
from facing.service.serving.stream import PendingFrame, StreamSession
from tests.frames import encode, frame_rgb
from tests.test_imports import REPO, ROOTS

PATH_ROOMS = ("facing.service.serving", "facing.service.frames")
INLINE = {"<listcomp>", "<genexpr>", "<dictcomp>", "<setcomp>", "<lambda>"}  # a function's own lines, not a call a reader follows
SOURCE_ROOTS = {str(REPO / folder): root for root, folder in ROOTS.items()}


def module_of(filename: str) -> str | None:
    for folder, root in SOURCE_ROOTS.items():
        if filename.startswith(folder + "/"):
            parts = Path(filename).relative_to(folder).with_suffix("").parts
            return ".".join((root, *parts)).removesuffix(".__init__")
    return None


@contextmanager
def calls_recorded() -> Iterator[list[tuple[str, str | None, str]]]:
    """Every call and return in this thread while the block runs: (event, module or None, function)."""
    events: list[tuple[str, str | None, str]] = []

    def record(frame: FrameType, event: str, arg: Any) -> None:
        if event in ("call", "return"):
            events.append((event, module_of(frame.f_code.co_filename), frame.f_code.co_name))

    sys.setprofile(record)
    try:
        yield events
    finally:
        sys.setprofile(None)


def stays(events: list[tuple[str, str | None, str]]) -> list[str]:
    """The modules a reader stays in, in order (the module's docstring says how the path is read)."""
    visited: list[str] = []
    read: set[tuple[str, str]] = set()
    stack: list[tuple[str | None, bool]] = []  # (module, whether its calls are followed)
    for event, module, function in events:
        if event == "return":
            if stack:  # the frames the recording began inside of return too
                stack.pop()
            continue
        callers = [entry for entry in stack if entry[0] is not None]
        caller = callers[-1][0] if callers else None
        followed = not callers or (callers[-1][1] and caller is not None and caller.startswith(PATH_ROOMS))
        if module is not None and followed and function not in INLINE:
            if (module, function) in read:
                followed = False
            else:
                read.add((module, function))
                if module != caller:
                    visited.append(module)
        stack.append((module, followed))
    return [module for module, _ in itertools.groupby(visited)]


def test_the_reading_counts_a_module_left_and_come_back_to_as_a_return() -> None:
    """The measure on a made-up trace: the path's own calls are followed, another room's are not."""
    serving, frames, perception = "facing.service.serving.stream", "facing.service.frames.stream", "facing.service.perception.pipeline"
    events = [
        ("call", serving, "process"),
        ("call", frames, "process"),
        ("call", perception, "analyse_frame"),
        ("call", "facing.core.crop", "cut_crops"),  # inside perception: its own business
        ("return", "facing.core.crop", "cut_crops"),
        ("return", perception, "analyse_frame"),
        ("call", frames, "<listcomp>"),
        ("return", frames, "<listcomp>"),
        ("call", perception, "analyse_frame"),  # read already
        ("return", perception, "analyse_frame"),
        ("call", "facing.service.tracking.tracking", "update"),
        ("return", "facing.service.tracking.tracking", "update"),
        ("call", perception, "tallest"),
        ("return", perception, "tallest"),
        ("return", frames, "process"),
        ("return", serving, "process"),
    ]
    assert stays(events) == [serving, frames, perception, "facing.service.tracking.tracking", perception]


@pytest.fixture(scope="module")
def traced_stays() -> list[str]:
    runtime = build_runtime(load_settings([]))
    session = StreamSession(None, runtime, Metrics(), Decoder(2, 10.0))  # type: ignore[arg-type]  # its frames' work never touches the socket
    camera = CameraModel(fx=800.0, fy=800.0, cx=384.0, cy=288.0, height_m=7.0, pitch_rad=0.6)
    # Detection on every frame: the path of a whole frame, whatever the machine's speed makes of the budget.
    session.work.frames.configure(StreamChange(camera=camera, robot=Pose2D(0.0, 0.0, 0.0), detect_every=1))
    frames = [encode(frame_rgb(n)) for n in (100, 101)]
    images = [decode_image(f, 4096 * 4096) for f in frames]  # decoded in the decoder's threads, before the frame's path
    session.work.process(
        PendingFrame(frames[0], 0, time.monotonic(), 0.0), images[0], time.perf_counter(), 0.0
    )  # the tracks start, the networks are warm
    with calls_recorded() as events:
        answer = session.work.process(PendingFrame(frames[1], 1, time.monotonic(), 1 / 7), images[1], time.perf_counter(), 0.0)
    assert len(answer.persons) >= 3 and all(p.seen.goal is not None for p in answer.persons if p.seen.position)
    return stays(events)


def test_a_stream_frame_passes_through_at_most_8_rooms_with_at_most_3_returns(traced_stays: list[str]) -> None:
    rooms = set(traced_stays)
    returns = len(traced_stays) - len(rooms)
    assert len(rooms) <= 8 and returns <= 3, f"{len(traced_stays)} stays in {len(rooms)} rooms, {returns} returns: {traced_stays}"
    # The path reached what it must: the frames room, the pipeline, the tracks and the planner.
    assert traced_stays[0] == "facing.service.serving.stream" and "facing.service.frames.stream" in rooms
    assert {"facing.service.perception.pipeline", "facing.service.tracking.tracking", "facing.service.planning.placement"} <= rooms


def test_the_path_never_comes_back_up_into_the_wire_types(traced_stays: list[str]) -> None:
    """The session is the path's only serving module: the answer is plain data, converted after it."""
    assert [m for m in traced_stays if m.startswith("facing.service.serving")] == ["facing.service.serving.stream"]
