"""PETS09-S2L1 (view 1): ground truth, calibration, walking-direction labels and crops.

Labels follow the data's own README (``../shared/data/pets09-s2l1/README.md`` beside a clone,
where the data lives, not in this repository): a person who walks faces where they walk, so θ is
the angle from person → camera to the walking direction on the ground plane (``docs/orientation.md``).
Persons 1, 9 and 13 are reserved for an independent evaluation and never get a label here.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Literal

import numpy as np
from numpy.typing import NDArray

from facing.core.orientation import angle_to_class, theta_from_walking

FPS: Final = 7.0
RESERVED_PERSONS: Final = frozenset({1, 9, 13})
TRAIN_PERSONS: Final = (2, 4, 5, 6, 7, 8, 10, 12, 14, 15, 16, 17, 18)
VAL_PERSONS: Final = (3, 11, 19)
VIDEO_PATH: Final = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
VIDEO_SHA256: Final = "45cddc9490be69345cbdab64ca583be65987e864ca408038e648db99e10516cf"

# Labelling rule of the dataset README: velocity over ±3 track samples, spanning ≥ 4 frames,
# kept only above 0.5 m/s so that standing people (whose facing is unknown) get no label.
VELOCITY_HALF_WINDOW: Final = 3
MIN_WINDOW_FRAMES: Final = 4
MIN_WALKING_SPEED_MPS: Final = 0.5

Split = Literal["train", "val"]


def default_data_dir() -> Path:
    """``FACING_PETS_DIR`` or ``../shared/data/pets09-s2l1`` beside the repository."""
    env = os.environ.get("FACING_PETS_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4] / "shared" / "data" / "pets09-s2l1"


def default_video_path() -> Path:
    return Path(os.environ.get("FACING_PETS_VIDEO", str(VIDEO_PATH)))


@dataclass(frozen=True)
class GroundTruth:
    """MOTChallenge rows: frame (1-based), person id, box [x, y, w, h] in pixels, world xy in metres."""

    frame: NDArray[np.int64]
    person: NDArray[np.int64]
    box: NDArray[np.float64]
    world_xy: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.frame.shape[0])


@dataclass(frozen=True)
class Labels:
    """Walking-direction labels, one row per kept ground-truth box."""

    frame: NDArray[np.int64]
    person: NDArray[np.int64]
    box: NDArray[np.float64]
    theta_deg: NDArray[np.float64]
    label: NDArray[np.int64]
    speed_mps: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    def select(self, mask: NDArray[np.bool_]) -> Labels:
        return Labels(self.frame[mask], self.person[mask], self.box[mask], self.theta_deg[mask], self.label[mask], self.speed_mps[mask])

    def class_counts(self) -> NDArray[np.int64]:
        return np.bincount(self.label, minlength=8).astype(np.int64)


def load_ground_truth(path: Path) -> GroundTruth:
    rows = np.loadtxt(path, delimiter=",", dtype=np.float64, ndmin=2)
    return GroundTruth(
        frame=rows[:, 0].astype(np.int64),
        person=rows[:, 1].astype(np.int64),
        box=rows[:, 2:6].copy(),
        world_xy=rows[:, 7:9].copy(),
    )


def rotation_zyx(rx: float, ry: float, rz: float) -> NDArray[np.float64]:
    """R = Rz·Ry·Rx, the Tsai calibration's convention."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return np.asarray(rot_z @ rot_y @ rot_x, dtype=np.float64)


def load_camera_centre(path: Path) -> NDArray[np.float64]:
    """Camera centre −Rᵀ·T in world metres (the calibration is in millimetres)."""
    extrinsic = ET.parse(path).getroot().find("Extrinsic")
    if extrinsic is None:
        raise ValueError(f"{path}: no <Extrinsic> element")
    a = {k: float(v) for k, v in extrinsic.attrib.items()}
    rotation = rotation_zyx(a["rx"], a["ry"], a["rz"])
    translation = np.array([a["tx"], a["ty"], a["tz"]])
    return np.asarray(-rotation.T @ translation / 1000.0, dtype=np.float64)


def walking_labels(
    gt: GroundTruth, camera_xy: NDArray[np.float64], fps: float = FPS, excluded: frozenset[int] = RESERVED_PERSONS
) -> Labels:
    """Label every box of a clearly walking person by walking direction (any MOTChallenge-style
    ground truth with ground-plane positions; PETS09-S2L1 is one case). ``excluded`` persons
    never get a label."""
    keep: list[int] = []
    theta: list[float] = []
    speed: list[float] = []
    for person_id in np.unique(gt.person):
        if int(person_id) in excluded:
            continue
        rows = np.flatnonzero(gt.person == person_id)
        rows = rows[np.argsort(gt.frame[rows], kind="stable")]
        frames = gt.frame[rows]
        xy = gt.world_xy[rows]
        for i in range(len(rows)):
            lo = max(0, i - VELOCITY_HALF_WINDOW)
            hi = min(len(rows) - 1, i + VELOCITY_HALF_WINDOW)
            span_frames = int(frames[hi] - frames[lo])
            if span_frames < MIN_WINDOW_FRAMES:
                continue
            velocity = (xy[hi] - xy[lo]) / (span_frames / fps)
            v = float(np.hypot(*velocity))
            if not np.isfinite(v) or v <= MIN_WALKING_SPEED_MPS:
                continue
            keep.append(int(rows[i]))
            theta.append(float(theta_from_walking(xy[i], velocity, camera_xy)))
            speed.append(v)
    index = np.asarray(keep, dtype=np.int64)
    theta_arr = np.asarray(theta, dtype=np.float64)
    return Labels(
        frame=gt.frame[index],
        person=gt.person[index],
        box=gt.box[index],
        theta_deg=theta_arr,
        label=angle_to_class(theta_arr),
        speed_mps=np.asarray(speed, dtype=np.float64),
    )


def load_labels(data_dir: Path | None = None) -> Labels:
    """All walking-direction labels of the non-reserved persons."""
    directory = data_dir or default_data_dir()
    gt = load_ground_truth(directory / "gt.txt")
    camera = load_camera_centre(directory / "calibration_View_001.xml")
    return walking_labels(gt, camera[:2])


def split_labels(labels: Labels, split: Split) -> Labels:
    persons = TRAIN_PERSONS if split == "train" else VAL_PERSONS
    return labels.select(np.isin(labels.person, persons))


def verify_video(path: Path) -> None:
    """Fail early, with a way out, when vtest.avi is missing."""
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: install Debian's opencv-doc (apt-get install -y opencv-doc) or point FACING_PETS_VIDEO at vtest.avi"
        )


def read_frames(video_path: Path, frame_numbers: set[int]) -> dict[int, NDArray[np.uint8]]:
    """RGB frames by ground-truth frame number (video frame i is ground-truth frame i + 1)."""
    import cv2

    verify_video(video_path)
    capture = cv2.VideoCapture(str(video_path))
    frames: dict[int, NDArray[np.uint8]] = {}
    last = max(frame_numbers, default=0)
    index = 0
    try:
        while index < last:
            ok, bgr = capture.read()
            if not ok:
                break
            index += 1
            if index in frame_numbers:
                frames[index] = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    finally:
        capture.release()
    missing = frame_numbers - frames.keys()
    if missing:
        raise ValueError(f"{video_path}: {len(missing)} frames missing, first {min(missing)}")
    return frames
