"""What a stream's frame may spend on landmarks, learned from the frames before it.

The session hands each frame's timings to ``LandmarkBudget.note`` and asks ``share`` before the
next: no clock is read here, so the sequence of shares for a sequence of timings is fixed, and the
tests give it one (``tests/service/serving/test_stream_budget.py``) instead of a loaded machine.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from facing.service.perception.pipeline import landmark_share

# The weight of the newest frame in the smoothed cost per person: a few frames' memory, so that
# one slow frame (the machine's load) moves the share by little.
NEWEST_WEIGHT = 0.3


@dataclass
class LandmarkBudget:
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
