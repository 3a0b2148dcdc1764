"""Tracking on PETS09-S2L1, as a stream that detects on every frame would see it.

The same detector, classifier and tracker as the WebSocket stream, replayed in process at the
video's 7 frames per second: track identity against the ground truth (MOTA and ID switches,
``motmetrics``), and orientation of the tracked val persons three ways: the net's answer on
the frame, smoothed over the track, and fused with the walking direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import motmetrics as mm
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from facing.core.boxes import iou_matrix
from facing.core.classifier import OrientationClassifier
from facing.core.metrics import class_distance
from facing.core.orientation import angle_to_class, circular_difference_deg
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for
from facing.service.frames.perceiver import Perceiver
from facing.service.tracking.tracking import Tracker

PETS_FPS = 7.0


@dataclass(frozen=True)
class TrackedFrame:
    frame: int
    boxes: NDArray[np.float64]  # N × 4
    track_ids: list[int]
    raw_deg: NDArray[np.float64]  # the net on this frame (continuous angle)
    smoothed_deg: NDArray[np.float64]
    fused_deg: NDArray[np.float64]


def replay(frames: dict[int, NDArray[np.uint8]], perceiver: Perceiver, fps: float = PETS_FPS) -> list[TrackedFrame]:
    tracker = Tracker()
    out = []
    for number in tqdm(sorted(frames), desc="tracking", unit="frame", leave=False):
        persons = [seen.person for seen in perceiver.perceive(frames[number]).persons]
        boxes = np.array([p.box for p in persons], dtype=np.float64).reshape(-1, 4)
        raw = np.array([p.orientation.continuous_deg for p in persons], dtype=np.float64)
        tracked = tracker.update(boxes, raw, number / fps)
        out.append(
            TrackedFrame(
                number,
                boxes,
                [t.track_id for t in tracked],
                raw,
                np.array([t.smoothed_deg for t in tracked]),
                np.array([t.fused_deg for t in tracked]),
            )
        )
    return out


def identity_metrics(tracked: list[TrackedFrame], gt: pets.GroundTruth) -> dict[str, Any]:
    accumulator = mm.MOTAccumulator(auto_id=False)
    for f in tracked:
        rows = gt.frame == f.frame
        # motmetrics' own iou_matrix calls np.asfarray, gone in NumPy 2: the same distances from ours.
        distances = 1.0 - iou_matrix(gt.box[rows], f.boxes) if len(f.boxes) else np.zeros((int(rows.sum()), 0))
        distances[distances > 0.5] = np.nan  # pairs under IoU 0.5 may not match
        accumulator.update(gt.person[rows].tolist(), f.track_ids, distances, frameid=f.frame)
    names = ["mota", "motp", "idf1", "num_switches", "num_fragmentations", "precision", "recall", "num_unique_objects", "mostly_tracked"]
    summary = mm.metrics.create().compute(accumulator, metrics=names, name="all")
    row = summary.loc["all"]
    return {
        "MOTA": round(float(row["mota"]), 3),
        "MOTP (1 − IoU)": round(float(row["motp"]), 3),
        "IDF1": round(float(row["idf1"]), 3),
        "ID switches": int(row["num_switches"]),
        "fragmentations": int(row["num_fragmentations"]),
        "precision": round(float(row["precision"]), 3),
        "recall": round(float(row["recall"]), 3),
        "persons": int(row["num_unique_objects"]),
        "mostly tracked": int(row["mostly_tracked"]),
    }


def orientation_of_tracked(tracked: list[TrackedFrame], labels: pets.Labels, min_iou: float = 0.5) -> list[dict[str, Any]]:
    """Top-1, within one class and mean error of the raw, smoothed and fused angles on the labelled boxes
    that a track covers (IoU ≥ ``min_iou``)."""
    by_frame = {f.frame: f for f in tracked}
    found: dict[str, list[float]] = {"raw": [], "smoothed": [], "fused": []}
    truth: list[float] = []
    for frame, box, theta in zip(labels.frame, labels.box, labels.theta_deg):
        f = by_frame.get(int(frame))
        if f is None or not len(f.boxes):
            continue
        overlap = iou_matrix(box[None], f.boxes)[0]
        best = int(np.argmax(overlap))
        if overlap[best] < min_iou:
            continue
        truth.append(float(theta))
        found["raw"].append(float(f.raw_deg[best]))
        found["smoothed"].append(float(f.smoothed_deg[best]))
        found["fused"].append(float(f.fused_deg[best]))
    theta_true = np.array(truth)
    rows = []
    what = {
        "raw": "the net, this frame alone",
        "smoothed": "smoothed over the track (walking fusion off)",
        "fused": "fused with the walking direction (on)",
    }
    for key, angles in found.items():
        rows.append({"orientation": what[key], "boxes": f"{len(truth)} of {len(labels)}", **angle_scores(np.array(angles), theta_true)})
    return rows


def angle_scores(predicted_deg: NDArray[np.float64], theta_true_deg: NDArray[np.float64]) -> dict[str, float]:
    """Top-1 and within-one-class of the predicted angles' classes, and their mean absolute error."""
    class_gap = class_distance(angle_to_class(predicted_deg), angle_to_class(theta_true_deg))
    return {
        "top-1": round(float(np.mean(class_gap == 0)), 3),
        "within one class": round(float(np.mean(class_gap <= 1)), 3),
        "MAE continuous (°)": round(float(np.mean(np.abs(circular_difference_deg(predicted_deg, theta_true_deg)))), 1),
    }


def tracking_report() -> dict[str, Any]:
    """Every PETS frame as a stream that detects on each, with the default settings: identity and orientation."""
    settings = load_settings([])
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    all_frames = pets.read_frames(pets.default_video_path(), set(range(1, int(gt.frame.max()) + 1)))
    tracked = replay(
        all_frames, Perceiver.configured(settings.landmarks, settings.planner.robot_radius_m, classifier, detector_for(settings))
    )
    return {
        "tracking_frames": len(tracked),
        "tracking": {
            "identity": identity_metrics(tracked, gt),
            "orientation": orientation_of_tracked(tracked, pets.split_labels(pets.load_labels(), "val")),
        },
    }
