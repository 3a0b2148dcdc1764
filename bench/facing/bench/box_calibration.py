"""Fitting a detector's boxes to tight person boxes.

HOG's 64×128 window holds a person with a margin all round, so its boxes are much looser
than ground-truth boxes (and than the crops the net was trained on). A calibration maps
each detected box to the box a person really fills: a centre shift and a width and height
scale, as fractions of the detected box, fitted as medians over matched pairs.

    python -m facing.bench.box_calibration                    # fits HOG on PETS09-S2L1's train persons
    python -m facing.bench.box_calibration --detector haar    # the same for the Haar cascade
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict

import numpy as np
from numpy.typing import NDArray

from facing.core.boxes import BoxCalibration, match_boxes
from facing.service.perception.detectors.registry import DETECTOR_NAMES


def fit_box_calibration(pairs: list[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> BoxCalibration:
    """Medians over (detected box, true box) pairs: robust to the odd bad match."""
    if not pairs:
        raise ValueError("no matched boxes to fit a calibration on")
    d = np.array([p[0] for p in pairs])
    t = np.array([p[1] for p in pairs])
    dx = ((t[:, 0] + t[:, 2] / 2) - (d[:, 0] + d[:, 2] / 2)) / d[:, 2]
    dy = ((t[:, 1] + t[:, 3] / 2) - (d[:, 1] + d[:, 3] / 2)) / d[:, 3]
    return BoxCalibration(
        dx=round(float(np.median(dx)), 4),
        dy=round(float(np.median(dy)), 4),
        sw=round(float(np.median(t[:, 2] / d[:, 2])), 4),
        sh=round(float(np.median(t[:, 3] / d[:, 3])), 4),
    )


def detection_f1(detected: list[NDArray[np.float64]], truth: list[NDArray[np.float64]], min_iou: float = 0.5) -> dict[str, float]:
    """Precision, recall and F1 over frames, one-to-one matches at IoU ≥ ``min_iou``."""
    tp = sum(len(match_boxes(d, t, min_iou)) for d, t in zip(detected, truth))
    n_det, n_true = sum(len(d) for d in detected), sum(len(t) for t in truth)
    precision, recall = tp / max(n_det, 1), tp / max(n_true, 1)
    return {
        "precision": round(precision, 4),
        "recall": round(recall, 4),
        "f1": round(2 * precision * recall / max(precision + recall, 1e-9), 4),
    }


def main(argv: list[str] | None = None) -> None:
    from facing.model import pets
    from facing.service.config.settings import load_settings
    from facing.service.frames.networks import detector_for

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--every", type=int, default=4, help="use every N-th frame")
    parser.add_argument("--detector", choices=[n for n in DETECTOR_NAMES if n != "yolo"], default="hog")  # yolo needs a model of your own
    args = parser.parse_args(argv)

    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    numbers = set(range(1, int(gt.frame.max()) + 1, args.every))
    frames = pets.read_frames(pets.default_video_path(), numbers)
    detector = detector_for(load_settings([]), args.detector)  # the service's detector (FACING_* settings apply) …
    detector.calibration = BoxCalibration()  # … uncalibrated
    pairs: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    raw: list[NDArray[np.float64]] = []
    truth: list[NDArray[np.float64]] = []
    train = np.isin(gt.person, pets.TRAIN_PERSONS)
    for number in sorted(numbers):
        boxes = detector.detect(frames[number]).boxes
        raw.append(boxes)
        truth.append(gt.box[gt.frame == number])
        # Fit only on the train persons: val and reserved people must not tune the detector.
        train_truth = gt.box[(gt.frame == number) & train]
        pairs += [(boxes[i], train_truth[j]) for i, j in match_boxes(boxes, train_truth, min_iou=0.3)]
    calibration = fit_box_calibration(pairs)
    report = {
        "frames": len(numbers),
        "pairs": len(pairs),
        "calibration": asdict(calibration),
        "all_persons_before": detection_f1(raw, truth),
        "all_persons_after": detection_f1([calibration.apply(b) for b in raw], truth),
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
