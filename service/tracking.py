"""Tracking people across a stream's frames: identities, smoothed orientation, stillness.

Detections are matched to tracks by box overlap with an optimal assignment
(``scipy.optimize.linear_sum_assignment``); orientation is smoothed on the circle (an
exponential average of unit vectors, so 350° and 10° average to 0°, not 180°). Stillness is
measured in the image for now: a person whose box centre moves less than
``still_speed`` box heights per second is standing still.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from service.box_calibration import iou_matrix


@dataclass
class Track:
    track_id: int
    box: NDArray[np.float64]
    heading: NDArray[np.float64]  # smoothed unit vector (cos θ, sin θ)
    last_time_s: float
    moving_since_s: float  # last time the person was seen moving
    misses: int = 0
    velocity: NDArray[np.float64] | None = None  # box [x, y, w, h] change per second

    def predicted_box(self, time_s: float) -> NDArray[np.float64]:
        """Where the box will be at ``time_s``, at constant velocity."""
        if self.velocity is None:
            return self.box
        return np.asarray(self.box + self.velocity * max(0.0, time_s - self.last_time_s), dtype=np.float64)

    @property
    def smoothed_deg(self) -> float:
        return float(np.rad2deg(np.arctan2(self.heading[1], self.heading[0])) % 360.0)


@dataclass(frozen=True)
class TrackedPerson:
    track_id: int
    smoothed_deg: float
    still_s: float


class Tracker:
    def __init__(self, min_iou: float = 0.2, max_misses: int = 10, smoothing: float = 0.4, still_speed: float = 0.15) -> None:
        self.min_iou = min_iou
        self.max_misses = max_misses
        self.smoothing = smoothing  # weight of the newest observation
        self.still_speed = still_speed
        self.tracks: list[Track] = []
        self._next_id = 1

    def predicted_boxes(self, time_s: float) -> NDArray[np.float64]:
        """The boxes of the tracks seen in the last frame, moved on to ``time_s``: what a frame
        without detection classifies."""
        live = [t.predicted_box(time_s) for t in self.tracks if t.misses == 0]
        return np.stack(live) if live else np.zeros((0, 4))

    def update(self, boxes: NDArray[np.float64], angles_deg: NDArray[np.float64], time_s: float) -> list[TrackedPerson]:
        """Match this frame's boxes to tracks; one answer per box, in the boxes' order."""
        unit = np.stack([np.cos(np.deg2rad(angles_deg)), np.sin(np.deg2rad(angles_deg))], axis=1) if len(boxes) else np.zeros((0, 2))
        assigned: dict[int, Track] = {}
        if self.tracks and len(boxes):
            overlap = iou_matrix(np.asarray(boxes, dtype=np.float64), np.stack([t.box for t in self.tracks]))
            rows, cols = linear_sum_assignment(-overlap)
            for r, c in zip(rows, cols):
                if overlap[r, c] >= self.min_iou:
                    assigned[int(r)] = self.tracks[int(c)]
        answers = []
        for i, box in enumerate(np.asarray(boxes, dtype=np.float64)):
            track = assigned.get(i)
            if track is None:
                track = Track(self._next_id, box, unit[i], time_s, time_s)
                self._next_id += 1
                self.tracks.append(track)
            else:
                dt = max(time_s - track.last_time_s, 1e-6)
                shift = np.hypot(*((box[:2] + box[2:] / 2) - (track.box[:2] + track.box[2:] / 2)))
                if shift / max(box[3], 1.0) / dt > self.still_speed:
                    track.moving_since_s = time_s
                velocity = (box - track.box) / dt
                track.velocity = velocity if track.velocity is None else 0.5 * track.velocity + 0.5 * velocity
                blended = (1 - self.smoothing) * track.heading + self.smoothing * unit[i]
                norm = np.linalg.norm(blended)
                track.heading = blended / norm if norm > 1e-9 else unit[i]
                track.box, track.last_time_s, track.misses = box, time_s, 0
            answers.append(TrackedPerson(track.track_id, round(track.smoothed_deg, 2), round(time_s - track.moving_since_s, 3)))
        seen = {a.track_id for a in answers}
        for track in self.tracks:
            if track.track_id not in seen:
                track.misses += 1
        self.tracks = [t for t in self.tracks if t.misses <= self.max_misses]
        return answers
