"""A stream's scheduler: for each frame, where to detect (the whole frame, one strip of it, or
nowhere, the tracks carrying on) and how many people get landmarks (``LandmarkBudget``), from
what the frames before it cost.

It holds no socket and reads no clock: the session asks ``plan`` before a frame and tells ``done``
what the frame cost, so a sequence of timings gives one sequence of plans, and the tests drive it
frame by frame (``tests/service/frames/test_scheduling.py``) instead of through a loaded server.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from facing.service.perception import strips

MAX_STRIPS = 3  # more strips would leave a part of the view unsearched for too many frames
# The weight of the newest frame in the smoothed cost per person: a few frames' memory, so that
# one slow frame (the machine's load) moves the share by little.
NEWEST_WEIGHT = 0.3


def landmark_share(budget_ms: float, rest_of_frame_ms: float, per_person_ms: float | None, people: int) -> int:
    """How many people a stream's frame can afford landmarks for: half of what its budget leaves
    after the rest of the frame (decoding, detection, the net), at least one, at most ``people``.
    Half, so that a frame's cost stays clear of both its budget and the frames' spacing when the
    machine's load moves; before a first reading (``per_person_ms`` None), all of them."""
    if people <= 0:
        return 0
    if per_person_ms is None or per_person_ms <= 0:
        return people
    affordable = 0.5 * max(budget_ms - rest_of_frame_ms, 0.0) / per_person_ms  # inf for a cost too small to divide by
    return max(1, int(min(float(people), affordable)))


@dataclass
class LandmarkBudget:
    """What a stream's frame may spend on landmarks, learned from the frames before it: the
    scheduler hands it each frame's timings (``note``) and asks its ``share`` before the next."""

    people: int  # the most people a frame reads landmarks for (``landmarks.people``)
    ms_per_person: float | None = None  # the landmarks' cost per person, smoothed over frames; None before any
    rest_of_frame_ms: float = 0.0  # the last frame's cost but for its landmarks and its detection

    def share(self, budget_ms: float, detect_ms: float) -> int:
        """How many people the next frame reads landmarks for, given what its detection will cost."""
        return landmark_share(budget_ms, self.rest_of_frame_ms + detect_ms, self.ms_per_person, self.people)

    def note(self, timings_ms: Mapping[str, float], read: int) -> None:
        """A frame's stage timings (``total``, and ``landmarks`` and ``detect`` where they ran) and
        how many people it read landmarks for."""
        landmarks_ms = timings_ms.get("landmarks", 0.0)
        self.rest_of_frame_ms = timings_ms["total"] - landmarks_ms - timings_ms.get("detect", 0.0)
        if read:
            per_person = landmarks_ms / read
            previous = self.ms_per_person
            self.ms_per_person = per_person if previous is None else (1 - NEWEST_WEIGHT) * previous + NEWEST_WEIGHT * per_person


def strip_count(full_frame_ms: float, budget_ms: float) -> int:
    """How many strips keep one frame's detection within half the budget (1: the whole frame)."""
    if full_frame_ms <= budget_ms / 2:
        return 1
    return min(MAX_STRIPS, math.ceil(full_frame_ms / (budget_ms / 2)))


class Detection(StrEnum):
    FULL = "full"  # detect on the whole frame
    STRIP = "strip"  # detect on one strip of it; tracks elsewhere carry on on their predicted boxes
    TRACKS = "none"  # no detection: classify the tracks' predicted boxes


@dataclass(frozen=True)
class FramePlan:
    """What one frame does, decided before it runs."""

    detection: Detection
    strip_index: int  # for Detection.STRIP: which strip, of strip_count
    strip_count: int
    detect_ms: float  # what its detection is expected to cost
    landmark_people: int  # how many of its tallest people get landmarks (this frame's share)
    turn: int  # the frame's place in the stream, for whose turn a share of one is
    budget_ms: float  # the latency budget it was planned for, that its answer is judged against

    @property
    def detected(self) -> bool:
        """Whether the detector runs on this frame (else the tracks' predicted boxes are classified)."""
        return self.detection is not Detection.TRACKS

    @property
    def label(self) -> str:
        """The answer's ``detection``: 'full', 'strip k/n' or 'none'."""
        if self.detection is Detection.STRIP:
            return f"strip {self.strip_index + 1}/{self.strip_count}"
        return self.detection.value

    def strip(self, width: int, tracked: NDArray[np.float64]) -> strips.Strip:
        """The columns a Detection.STRIP frame searches, overlapping more than the widest tracked person."""
        return strips.strip(width, self.strip_index, self.strip_count, strips.overlap_for(width, tracked))


@dataclass
class StreamScheduler:
    """Detection mode by ``detect_every``: with N, the whole frame every N-th frame and the tracks in
    between. With None ('auto'): every frame, on the whole of it while that costs at most half the
    budget, else on one of 2 or 3 strips in turn (``perception.strips``), so that no answer waits
    for a whole frame; for a detector whose cost does not follow the area (a network that scales any
    input to its own size), a strip would cost what the frame does, so the whole frame every 2nd or
    3rd frame instead. A frame with no tracks is always detected whole."""

    budget_ms: float
    cost_follows_area: bool  # the detector's: whether part of a frame costs less than the whole
    landmark_people: int  # the most people a frame reads landmarks for (0: no landmark pass)
    detect_every: int | None = None  # None: 'auto'
    full_frame_ms: float = 0.0  # the last whole frame's detection, or a strip's scaled up to the frame
    frames_since_detection: int = 0
    strip_turn: int = 0
    begun: int = 0  # frames planned and begun: the next one's turn
    landmarks: LandmarkBudget = field(init=False)

    def __post_init__(self) -> None:
        self.landmarks = LandmarkBudget(self.landmark_people)

    def plan(self, has_tracks: bool) -> FramePlan:
        """The next frame's plan; asking changes nothing."""
        count = strip_count(self.full_frame_ms, self.budget_ms)
        detection = self.detection(has_tracks, count)
        detect_ms = {Detection.FULL: self.full_frame_ms, Detection.STRIP: self.full_frame_ms / count, Detection.TRACKS: 0.0}[detection]
        share = self.landmarks.share(self.budget_ms, detect_ms) if self.landmark_people else 0
        return FramePlan(detection, self.strip_turn % count, count, detect_ms, share, self.begun, self.budget_ms)

    def detection(self, has_tracks: bool, strip_count: int) -> Detection:
        if not has_tracks:
            return Detection.FULL
        if self.detect_every is not None:
            return Detection.FULL if self.frames_since_detection + 1 >= self.detect_every else Detection.TRACKS
        if strip_count == 1:
            return Detection.FULL
        if not self.cost_follows_area:
            return Detection.FULL if self.frames_since_detection + 1 >= strip_count else Detection.TRACKS
        return Detection.STRIP

    def begin(self, plan: FramePlan) -> None:
        """The planned frame starts: what follows from its plan alone (the frames since a
        detection, the strips' and the landmarks' turns) counts now, so that a stream may plan
        its next frame before this one is done (the two-stage pipeline)."""
        if plan.detection is Detection.TRACKS:
            self.frames_since_detection += 1
        else:
            self.frames_since_detection = 0
        if plan.detection is Detection.STRIP:
            self.strip_turn += 1
        self.begun += 1

    def done(self, plan: FramePlan, timings_ms: Mapping[str, float], landmarks_read: int, searched_fraction: float = 1.0) -> None:
        """What the begun frame cost: its stage timings (``total``, and ``detect`` and ``landmarks``
        where they ran), how many people it read landmarks for, and for a strip the fraction of the
        frame's width it searched."""
        if plan.detection is not Detection.TRACKS:
            # What a whole frame would cost, from what this one (or its strip) cost: keeps the strip count honest.
            self.full_frame_ms = timings_ms["detect"] / max(searched_fraction, 1e-6)
        self.landmarks.note(timings_ms, landmarks_read)
