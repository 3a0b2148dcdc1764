"""Tracking people across a stream's frames: identities, smoothed orientation, walking, stillness.

Each track runs a constant-velocity Kalman filter on its box (``service.kalman``); detections
are matched to the tracks' predicted boxes by overlap with an optimal assignment
(``scipy.optimize.linear_sum_assignment``). Orientation is smoothed on the circle (an
exponential average of unit vectors, so 350° and 10° average to 0°, not 180°).

People face where they walk. A track's walking direction comes from its foot point over the
last second: on the floor in metres when a camera model is known, else in the image, read as a
map seen from above with the camera at the bottom (down the image is toward the camera, θ = 0°;
right is θ = 90°, as ``orientation.md`` has it). Above a walking speed, the fused orientation
leans toward the walking direction; below a stillness speed the person stands still, and the
stillness timer (the paper's robot moves after 2.5 s of it) runs.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from facing.core.boxes import clip_boxes, iou_matrix
from facing.core.geometry import CameraModel, ground_point
from facing.core.orientation import circular_difference_deg
from facing.service.tracking.kalman import BoxKalman


@dataclass(frozen=True)
class MotionThresholds:
    """Speeds in metres per second on the floor, or box heights per second in the image."""

    still: float  # slower than this is standing still
    walking: float  # faster than this is walking, and the walking direction is trusted fully


FLOOR = MotionThresholds(still=0.15, walking=0.5)
IMAGE = MotionThresholds(still=0.08, walking=0.3)
WALKING_WEIGHT = 0.7  # share of the walking direction in the fused orientation at full walking speed
# A stream's clock may jump: a client restarts, mixes its capture times with none, or sends a time
# far off. Tracks live across steps of at most MAX_GAP_S forward and BACKWARD_TOLERANCE_S back (a
# little capture jitter); any other step starts the tracks afresh, so no filter is ever moved on by
# a gap it cannot model (a step of 1e308 s once left every filter, and every later frame, broken).
MAX_GAP_S = 10.0
BACKWARD_TOLERANCE_S = 1.0
# A predicted box with less than this share of its area inside the frame is not carried over: the
# person is walking out of view, and a detection picks them up again if they come back.
MIN_VISIBLE = 0.5
# Issue 39's R2 (docs/variants.md): how due a track's landmarks are grows with the seconds since
# they were read, by how fast the person turns (per TURN_DUE_DEG_S) and walks (per walking speed),
# and by how unsure that reading was; a track never read is due first.
TURN_DUE_DEG_S = 90.0
TURN_SMOOTHING = 0.5  # weight of the newest step in a track's turning rate


def due_score(age_s: float | None, turn_deg_s: float, speed: float, walking_speed: float, confidence: float) -> float:
    """How due a track's next landmark reading is (higher: sooner): ``age_s`` since its last one
    (None: never read, due before any read one), scaled up by its turning rate, its walking speed
    against ``walking_speed`` and how unsure the last reading was (``confidence`` 0…1)."""
    if age_s is None:
        return math.inf
    return max(age_s, 0.0) * (1.0 + turn_deg_s / TURN_DUE_DEG_S) * (1.0 + speed / walking_speed) * (2.0 - min(max(confidence, 0.0), 1.0))


def unit(angle_deg: float) -> NDArray[np.float64]:
    return np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])


def angle_of(vector: NDArray[np.float64]) -> float:
    return math.degrees(math.atan2(float(vector[1]), float(vector[0]))) % 360.0


def walking_theta_deg(
    velocity: tuple[float, float], position: tuple[float, float] | None, camera_xy: tuple[float, float] = (0.0, 0.0)
) -> float:
    """θ of a person walking with ``velocity``: on the floor (base frame, with their ``position``;
    θ is measured from the direction to the camera's floor point ``camera_xy``, which a camera
    mounted off the base frame's origin moves) or, with ``position`` None, in the image (pixels:
    u right, v down)."""
    vx, vy = velocity
    if position is None:
        return math.degrees(math.atan2(vx, vy)) % 360.0
    # −(p − c), not c − p: with the camera at the origin, exactly the old atan2(−y, −x), signed zeros and all
    bearing_to_camera = math.atan2(-(position[1] - camera_xy[1]), -(position[0] - camera_xy[0]))
    return (math.degrees(math.atan2(vy, vx) - bearing_to_camera)) % 360.0


@dataclass
class Track:
    track_id: int
    filter: BoxKalman
    heading: NDArray[np.float64]  # smoothed unit vector (cos θ, sin θ) of the classifier's answers
    last_time_s: float
    moving_since_s: float  # last time the person was seen moving
    misses: int = 0
    # (time, foot point) over the last second: floor metres or image pixels, as ``on_floor`` says
    footprints: deque[tuple[float, float, float]] = field(default_factory=lambda: deque(maxlen=64))
    on_floor: bool = False
    read_s: float | None = None  # when its landmarks were last read; None: never
    read_confidence: float = 0.0  # the confidence of the answer that reading gave
    turn_deg_s: float = 0.0  # how fast its smoothed θ turns, smoothed
    speed: float = 0.0  # its walking speed at the last update (m/s or heights/s)

    @property
    def box(self) -> NDArray[np.float64]:
        return self.filter.box

    def predicted_box(self, time_s: float) -> NDArray[np.float64]:
        return self.filter.predicted(time_s - self.last_time_s)

    @property
    def smoothed_deg(self) -> float:
        return angle_of(self.heading)

    def foot_velocity(self, window_s: float) -> tuple[float, float] | None:
        """Least-squares velocity of the foot point over the last ``window_s``; None if too little seen."""
        recent = [p for p in self.footprints if p[0] >= self.last_time_s - window_s]
        if len(recent) < 3 or recent[-1][0] - recent[0][0] < window_s / 3:
            return None
        t, x, y = np.array(recent).T
        t = t - t.mean()
        denominator = float(t @ t)
        return float(t @ (x - x.mean()) / denominator), float(t @ (y - y.mean()) / denominator)


@dataclass(frozen=True)
class TrackedPerson:
    track_id: int
    smoothed_deg: float  # the classifier's answers smoothed over the track
    walking_deg: float | None  # θ of the walking direction, when walking
    speed: float  # m/s on the floor, or box heights per second in the image
    speed_unit: str  # "m/s" or "heights/s"
    fused_deg: float  # smoothed, leaning toward walking_deg by how fast the person walks
    still_s: float
    landmarks_age_s: float | None = None  # since the track's landmarks were last read (0: this frame); None: never


class Tracker:
    def __init__(
        self,
        min_iou: float = 0.2,
        max_misses: int = 10,
        smoothing: float = 0.4,
        walking_weight: float = WALKING_WEIGHT,
        window_s: float = 1.0,
    ) -> None:
        self.min_iou = min_iou
        self.max_misses = max_misses
        self.smoothing = smoothing  # weight of the newest observation
        self.walking_weight = walking_weight  # share of the walking direction in the fused answer at full walking speed; 0 turns fusion off
        self.window_s = window_s
        self.tracks: list[Track] = []
        self._next_id = 1
        self.clock_s: float | None = None  # the time of the last frame seen

    def advance_clock(self, time_s: float) -> None:
        """Move on to ``time_s``; forget every track if the clock jumped (``MAX_GAP_S``)."""
        if self.clock_s is not None and not -BACKWARD_TOLERANCE_S <= time_s - self.clock_s <= MAX_GAP_S:
            self.tracks = []  # identities go on from _next_id: a new track is never mistaken for an old one
        self.clock_s = time_s

    def predicted_boxes(self, time_s: float, width: int, height: int) -> NDArray[np.float64]:
        """The boxes of the tracks seen in the last frame, moved on to ``time_s`` and clipped to
        the ``width`` × ``height`` frame: what a frame without detection classifies. A track whose
        box has left the frame is not carried; unmatched, it is forgotten after ``max_misses``."""
        live = [t.predicted_box(time_s) for t in self.tracks if t.misses == 0]
        if not live:
            return np.zeros((0, 4))
        clipped, inside = clip_boxes(np.stack(live), width, height)
        keep = (clipped[:, 2] >= 1) & (clipped[:, 3] >= 1) & (inside >= MIN_VISIBLE)
        return clipped[keep]

    def _assign(self, boxes: NDArray[np.float64], time_s: float) -> dict[int, Track]:
        if not self.tracks or not len(boxes):
            return {}
        overlap = iou_matrix(boxes, np.stack([t.predicted_box(time_s) for t in self.tracks]))
        rows, cols = linear_sum_assignment(-overlap)
        return {int(r): self.tracks[int(c)] for r, c in zip(rows, cols) if overlap[r, c] >= self.min_iou}

    def due_order(self, boxes: NDArray[np.float64], time_s: float) -> list[int]:
        """The boxes (N × 4, this frame's, before ``update``) by how due their tracks' landmark
        readings are (``due_score``), most due first; new people and people never read first, the
        taller first among equals. Changes nothing."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        assigned = self._assign(boxes, time_s)
        scores = []
        for i in range(len(boxes)):
            track = assigned.get(i)
            if track is None:
                scores.append(math.inf)
                continue
            age = None if track.read_s is None else time_s - track.read_s
            walking = (FLOOR if track.on_floor else IMAGE).walking
            scores.append(due_score(age, track.turn_deg_s, track.speed, walking, track.read_confidence))
        return sorted(range(len(boxes)), key=lambda i: (-scores[i], -boxes[i, 3], i))

    def update(
        self,
        boxes: NDArray[np.float64],
        angles_deg: NDArray[np.float64],
        time_s: float,
        camera: CameraModel | None = None,
        weights: NDArray[np.float64] | None = None,
        read_confidences: NDArray[np.float64] | None = None,
    ) -> list[TrackedPerson]:
        """Match this frame's boxes to tracks; one answer per box, in the boxes' order.

        ``weights`` (0…1 per box, 1 if None) scale how far each answer moves its track's smoothed
        θ: 0 keeps what the track carries (a new track still starts from the answer).
        ``read_confidences``: per box, the confidence of an answer its landmarks were read for this
        frame, NaN where they were not (None: none read)."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        trust = np.ones(len(boxes)) if weights is None else np.clip(np.asarray(weights, dtype=np.float64), 0.0, 1.0)
        read = np.full(len(boxes), np.nan) if read_confidences is None else np.asarray(read_confidences, dtype=np.float64)
        self.advance_clock(time_s)
        assigned = self._assign(boxes, time_s)
        answers = []
        for i, box in enumerate(boxes):
            observed = unit(float(angles_deg[i]))
            track = assigned.get(i)
            if track is None:
                track = Track(self._next_id, BoxKalman(box), observed, time_s, time_s)
                self._next_id += 1
                self.tracks.append(track)
            else:
                before, elapsed = track.smoothed_deg, time_s - track.last_time_s
                track.filter.predict(elapsed)
                track.filter.update(box)
                step = self.smoothing * float(trust[i])
                blended = (1 - step) * track.heading + step * observed
                norm = np.linalg.norm(blended)
                track.heading = blended / norm if norm > 1e-9 else observed
                track.last_time_s, track.misses = time_s, 0
                if elapsed > 0:
                    turning = abs(float(circular_difference_deg(track.smoothed_deg, before))) / elapsed
                    track.turn_deg_s = (1 - TURN_SMOOTHING) * track.turn_deg_s + TURN_SMOOTHING * turning
            if not math.isnan(read[i]):
                track.read_s, track.read_confidence = time_s, float(read[i])
            answers.append(self._describe(track, time_s, camera))
        seen = {a.track_id for a in answers}
        for track in self.tracks:
            if track.track_id not in seen:
                track.misses += 1
        self.tracks = [t for t in self.tracks if t.misses <= self.max_misses]
        return answers

    def _describe(self, track: Track, time_s: float, camera: CameraModel | None) -> TrackedPerson:
        x, y, w, h = track.box
        floor = ground_point(camera, x + w / 2, y + h) if camera else None
        on_floor = floor is not None
        if on_floor != track.on_floor:  # a camera came or went: old footprints are in other units
            track.footprints.clear()
            track.on_floor = on_floor
        foot_x, foot_y = floor if floor is not None else (float(x + w / 2), float(y + h))
        track.footprints.append((time_s, foot_x, foot_y))
        velocity = track.foot_velocity(self.window_s)
        thresholds = FLOOR if on_floor else IMAGE
        speed = 0.0 if velocity is None else math.hypot(*velocity) / (1.0 if on_floor else max(h, 1.0))
        if velocity is not None and speed > thresholds.still:
            track.moving_since_s = time_s
        walking_deg = None
        fused = track.heading
        if velocity is not None and speed > thresholds.still:
            walking_deg = walking_theta_deg(velocity, floor, (camera.x_m, camera.y_m) if camera else (0.0, 0.0))
            strength = min(1.0, (speed - thresholds.still) / (thresholds.walking - thresholds.still))
            weight = self.walking_weight * strength
            blended = (1 - weight) * track.heading + weight * unit(walking_deg)
            norm = np.linalg.norm(blended)
            fused = blended / norm if norm > 1e-9 else track.heading
        track.speed = speed
        return TrackedPerson(
            track_id=track.track_id,
            smoothed_deg=round(track.smoothed_deg, 2),
            walking_deg=None if walking_deg is None else round(walking_deg, 2),
            speed=round(speed, 3),
            speed_unit="m/s" if on_floor else "heights/s",
            fused_deg=round(angle_of(fused), 2),
            still_s=round(time_s - track.moving_since_s, 3),
            landmarks_age_s=None if track.read_s is None else round(time_s - track.read_s, 3),
        )
