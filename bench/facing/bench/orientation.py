"""Orientation on the PETS val persons: our CNN, HOG + SVM, MoveNet's keypoints alone and fused
with the CNN, the 3D landmarks alone and fused as served, and MediaPipe Pose's keypoint yaw.

All see the same 681 labelled boxes; each row gives its accuracy and its milliseconds per person
on this machine. MediaPipe runs in its own interpreter (``bench/facing/bench/mediapipe_peer.py``).
"""

from __future__ import annotations

import json
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.bench.tracking import angle_scores
from facing.core.boxes import match_boxes
from facing.core.classifier import OrientationClassifier
from facing.core.metrics import orientation_metrics
from facing.model import pets
from facing.model.dataset import build_crop_set
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE, BUNDLED_MOVENET
from facing.service.perception.detectors.movenet import MoveNetDetector, centred_person
from facing.service.perception.keypoint_orientation import DEFAULT_KAPPA, REFINED_KAPPA, fuse, keypoint_theta
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import fused_orientation

REPO = Path(__file__).resolve().parents[3]
PASSES = 7  # timed passes of the CNN over the val crops
PEER_SIZE = 256  # MediaPipe Pose's input is a square; it finds the person in it itself


def square_crops(labels: pets.Labels, context: float = 1.3) -> NDArray[np.uint8]:
    """Square crops of side ``context`` × the box's height around each box, for a pose model."""
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    crops = []
    for frame_number, (x, y, w, h) in zip(labels.frame, labels.box):
        frame = frames[int(frame_number)]
        side = context * max(w, h)
        cx, cy = x + w / 2, y + h / 2
        x0, y0 = int(round(cx - side / 2)), int(round(cy - side / 2))
        s = int(round(side))
        pad = s
        padded = cv2.copyMakeBorder(frame, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
        crop = padded[y0 + pad : y0 + pad + s, x0 + pad : x0 + pad + s]
        crops.append(cv2.resize(crop, (PEER_SIZE, PEER_SIZE), interpolation=cv2.INTER_LINEAR))
    return np.stack(crops)


def cnn_row(model_path: Path, labels: pets.Labels) -> tuple[dict[str, Any], NDArray[np.float32]]:
    """The CNN's row, and its probabilities for each labelled box."""
    classifier = OrientationClassifier.load(model_path)
    crops = build_crop_set(labels, classifier.config)
    classifier.classify(crops.images[:32])

    def one_pass() -> tuple[NDArray[np.float32], float]:
        started = time.perf_counter()
        answers = np.concatenate([classifier.classify(crops.images[i : i + 32]) for i in range(0, len(crops), 32)])
        return answers, (time.perf_counter() - started) * 1000 / len(crops)

    # One pass over the crops lasts under a second, so one hiccup of the shared machine moves it
    # by a fifth; the median of several passes is as steady as MediaPipe's median per person.
    passes = [one_pass() for _ in range(PASSES)]
    probabilities = passes[0][0]
    ms = float(np.median([t for _, t in passes]))
    row = {
        "method": f"Facing CNN (bundled ONNX, batches of 32, 1 thread, median of {PASSES} passes)",
        "persons answered": f"{len(crops)} of {len(labels)}",
        **metric_columns(probabilities, labels),
        "ms per person": round(ms, 3),
    }
    return row, probabilities


def metric_columns(probabilities: NDArray[np.floating], labels: pets.Labels) -> dict[str, float]:
    m = orientation_metrics(probabilities, labels.label, labels.theta_deg)
    return {
        "top-1": round(m.top1, 3),
        "within one class": round(m.within_one_class, 3),
        "MAE continuous (°)": round(m.mae_continuous_deg, 1),
    }


def keypoints_in_crops(labels: pets.Labels) -> tuple[list[float | None], float]:
    """MoveNet's keypoint θ for the person each square crop is centred on, and the median
    milliseconds per crop."""
    detector = MoveNetDetector(BUNDLED_MOVENET, size=PEER_SIZE)
    thetas: list[float | None] = []
    times = []
    for crop in square_crops(labels):
        started = time.perf_counter()
        found = detector.detect(crop)
        times.append((time.perf_counter() - started) * 1000)
        if len(found) == 0 or found.keypoints is None:
            thetas.append(None)
            continue
        thetas.append(keypoint_theta(found.keypoints[centred_person(found.boxes, PEER_SIZE)]))
    return thetas, float(np.median(times))


def keypoints_in_frames(labels: pets.Labels, size: int = 512, refine_people: int = 0) -> list[float | None]:
    """MoveNet's keypoint θ as the service gets it with ``--detectors.default movenet --detectors.movenet.size 512``
    (and ``--detectors.movenet.refine-people``): from whole frames, for the detection that overlaps each
    labelled box at IoU ≥ 0.5."""
    detector = MoveNetDetector(BUNDLED_MOVENET, size=size, refine_people=refine_people)
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    found = {number: detector.detect(frame) for number, frame in frames.items()}
    thetas: list[float | None] = []
    for number, box in zip(labels.frame, labels.box):
        detections = found[int(number)]
        pairs = match_boxes(detections.boxes, box[None], min_iou=0.5)
        keypoints = detections.keypoints
        thetas.append(keypoint_theta(keypoints[pairs[0][0]]) if pairs and keypoints is not None else None)
    return thetas


def fused(probabilities: NDArray[np.floating], thetas: list[float | None], kappa: float) -> NDArray[np.float64]:
    return np.array([p if t is None else fuse(p, t, kappa) for p, t in zip(probabilities, thetas)])


def movenet_rows(
    labels: pets.Labels, probabilities: NDArray[np.floating], in_frames: list[float | None], kappa: float = DEFAULT_KAPPA
) -> list[dict[str, Any]]:
    in_crops, ms = keypoints_in_crops(labels)
    refined = keypoints_in_frames(labels, refine_people=6)
    answered = np.array([t is not None for t in in_crops])
    # A person MoveNet finds no keypoints for counts as wrong, half a turn away (as for MediaPipe).
    alone = np.array([t if t is not None else (theta + 180.0) % 360 for t, theta in zip(in_crops, labels.theta_deg)])
    return [
        {
            "method": f"MoveNet MultiPose keypoints alone (shoulders, hips and nose → θ; the same square crops at {PEER_SIZE})",
            "persons answered": f"{int(answered.sum())} of {len(labels)}",
            **angle_scores(alone, labels.theta_deg),
            "ms per person": round(ms, 2),
        },
        {
            "method": f"Facing CNN + MoveNet keypoints of the square crops (κ = {kappa:g})",
            "persons answered": f"{len(labels)} of {len(labels)}",
            **metric_columns(fused(probabilities, in_crops, kappa), labels),
            "ms per person": None,
        },
        {
            "method": f"Facing CNN + MoveNet keypoints of whole frames at 512 (κ = {kappa:g}; as `--detectors.default movenet --detectors.movenet.size 512` serves)",
            "persons answered": f"{len(labels)} of {len(labels)} ({sum(t is not None for t in in_frames)} with keypoints)",
            **metric_columns(fused(probabilities, in_frames, kappa), labels),
            "ms per person": None,
        },
        {
            "method": f"… with every person's keypoints found again on their own crop (`--detectors.movenet.refine-people 6`, κ = {kappa:g})",
            "persons answered": f"{len(labels)} of {len(labels)} ({sum(t is not None for t in refined)} with keypoints)",
            **metric_columns(fused(probabilities, refined, kappa), labels),
            "ms per person": None,
        },
        {
            "method": f"… weighed in at κ = {REFINED_KAPPA:g}, the robot's (`--landmarks.keypoint-kappa {REFINED_KAPPA:g}`)",
            "persons answered": f"{len(labels)} of {len(labels)} ({sum(t is not None for t in refined)} with keypoints)",
            **metric_columns(fused(probabilities, refined, REFINED_KAPPA), labels),
            "ms per person": None,
        },
    ]


def landmark_rows(labels: pets.Labels, probabilities: NDArray[np.floating], keypoints: list[float | None]) -> list[dict[str, Any]]:
    """BlazePose's θ on each labelled box, alone and weighed in as the service weighs it in
    (``pipeline.fused_orientation``), with and without MoveNet's whole-frame keypoints."""
    landmarker = BodyLandmarker.load(BUNDLED_BLAZEPOSE)
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    readings, times = [], []
    for number, box in zip(labels.frame, labels.box):
        started = time.perf_counter()
        readings.append(landmarker.landmarks(frames[int(number)], box))
        times.append((time.perf_counter() - started) * 1000)
    # A person without a θ counts as wrong, half a turn away (as for MoveNet and MediaPipe).
    alone = np.array([r.theta_deg if r.theta_deg is not None else (t + 180.0) % 360 for r, t in zip(readings, labels.theta_deg)])
    heights = labels.box[:, 3].astype(float)

    def served(keypoint_degs: list[float | None], kappa: float) -> NDArray[np.float64]:
        return np.array(
            [
                fused_orientation(p, h, k, kappa, r, elevated=True).probabilities  # PETS's camera is 7 m up
                for p, h, k, r in zip(probabilities, heights, keypoint_degs, readings)
            ]
        )

    return [
        {
            "method": "3D landmarks alone (bundled BlazePose full on each box; shoulder-line θ)",
            "persons answered": f"{sum(r.theta_deg is not None for r in readings)} of {len(labels)}",
            **angle_scores(alone, labels.theta_deg),
            "ms per person": round(float(np.median(times)), 2),
        },
        {
            "method": "fused, as served: Facing CNN + 3D landmarks (`--landmarks.people`)",
            "persons answered": f"{len(labels)} of {len(labels)}",
            **metric_columns(served([None] * len(labels), 0.0), labels),
            "ms per person": None,
        },
        {
            "method": f"fused, as served: Facing CNN + MoveNet keypoints of whole frames at 512 (κ = {DEFAULT_KAPPA:g}) + 3D landmarks",
            "persons answered": f"{len(labels)} of {len(labels)} ({sum(k is not None for k in keypoints)} with keypoints)",
            **metric_columns(served(keypoints, DEFAULT_KAPPA), labels),
            "ms per person": None,
        },
    ]


def hog_svm_rows() -> list[dict[str, Any]]:
    from facing.model.baselines import run_baselines

    with tempfile.TemporaryDirectory() as out:
        evaluations = run_baselines(Path(out))
    return [
        {
            "method": e.name,
            "persons answered": f"{e.metrics['count']} of {e.metrics['count']}",
            "top-1": round(e.metrics["top1"], 3),
            "within one class": round(e.metrics["within_one_class"], 3),
            "MAE continuous (°)": round(e.metrics["mae_continuous_deg"], 1),
            "ms per person": None,
        }
        for e in evaluations
    ]


def mediapipe_row(python: str, labels: pets.Labels) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as work:
        crops_path, answers_path = Path(work) / "crops.npz", Path(work) / "answers.json"
        np.savez(crops_path, images=square_crops(labels))
        subprocess.run(
            [python, str(Path(__file__).with_name("mediapipe_peer.py")), str(crops_path), str(answers_path)], check=True, timeout=3600
        )
        answers = json.loads(answers_path.read_text())
    thetas = answers["theta_deg"]
    found = np.array([t is not None for t in thetas])
    # A person MediaPipe finds no pose in counts as wrong, half a turn away.
    predicted = np.array([t if t is not None else (theta + 180.0) % 360 for t, theta in zip(thetas, labels.theta_deg)])
    return {
        "method": f"MediaPipe Pose {answers['mediapipe']} (world landmarks → torso yaw)",
        "persons answered": f"{int(found.sum())} of {len(labels)}",
        **angle_scores(predicted, labels.theta_deg),
        "ms per person": round(float(np.median(answers["ms"])), 2),
    }


def bench_orientation(model_path: Path, mediapipe_python: str | None) -> list[dict[str, Any]]:
    labels = pets.split_labels(pets.load_labels(), "val")
    cnn, probabilities = cnn_row(model_path, labels)
    in_frames = keypoints_in_frames(labels)  # the whole-frame keypoints, read once for both fusions
    rows = [cnn, *hog_svm_rows(), *movenet_rows(labels, probabilities, in_frames), *landmark_rows(labels, probabilities, in_frames)]
    if mediapipe_python:
        rows.append(mediapipe_row(mediapipe_python, labels))
        cnn, peer = rows[0], rows[-1]
        rows[0]["times faster than MediaPipe"] = round(peer["ms per person"] / cnn["ms per person"])
    return rows
