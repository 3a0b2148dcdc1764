"""Fitting CenterNet's score threshold and shortest person on PETS09-S2L1's train persons.

CenterNet's low-scored detections are people far away and small objects (cones, bins, a rock)
alike; below a height, they are nearly all objects. Every pair of (threshold, height) on a grid is
scored by F1 at IoU ≥ 0.5 against the train persons' boxes. A detection that overlaps a val or
reserved person (IoU ≥ 0.5) is left out of the count, neither right nor wrong, so those persons
tune nothing. The best F1 wins; within 0.002 of it, the lower threshold (more recall for the people a
robot meets, whom PETS cannot show). The fitted box calibration is reported beside it.

    python -m facing.bench.centernet_fit            # every 4th frame, about a minute
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.bench.box_calibration import detection_f1, fit_box_calibration
from facing.core.boxes import match_boxes
from facing.service.perception.detectors.centernet import DETECTOR as CENTERNET
from facing.service.perception.detectors.centernet import CenterNetDetector, person_boxes

THRESHOLDS = (0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5)
MIN_HEIGHTS = (0.0, 16.0, 24.0, 32.0, 40.0, 48.0, 56.0)
TIE = 0.002


def without_others(boxes: NDArray[np.float64], others: NDArray[np.float64]) -> NDArray[np.float64]:
    """``boxes`` less those that match a person who may not tune the detector."""
    matched = {i for i, _ in match_boxes(boxes, others, min_iou=0.5)}
    return boxes[[i for i in range(len(boxes)) if i not in matched]].reshape(-1, 4)


def fit(every: int = 4) -> dict[str, Any]:
    """The grid, the chosen threshold and height, and the box calibration they would take."""
    from facing.model import pets
    from facing.service.config.settings import load_settings

    settings = load_settings([])
    detector = CenterNetDetector(settings.detectors.own(CENTERNET).model_path, onnx=settings.server.onnx())
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    numbers = sorted(set(range(1, int(gt.frame.max()) + 1, every)))
    frames = pets.read_frames(pets.default_video_path(), set(numbers))
    train = np.isin(gt.person, pets.TRAIN_PERSONS)
    outputs = [detector.raw_output(frames[number]) for number in numbers]
    train_truth = [gt.box[(gt.frame == number) & train] for number in numbers]
    other_truth = [gt.box[(gt.frame == number) & ~train] for number in numbers]

    def found(threshold: float, min_height: float) -> list[NDArray[np.float64]]:
        return [
            person_boxes(heatmap, sides, scale, threshold, min_height, settings.detectors.nms_iou)[0] for heatmap, sides, scale in outputs
        ]

    grid = []
    for threshold in THRESHOLDS:
        for min_height in MIN_HEIGHTS:
            kept = [without_others(boxes, others) for boxes, others in zip(found(threshold, min_height), other_truth)]
            grid.append({"threshold": threshold, "min_height": min_height, **detection_f1(kept, train_truth)})
    best_f1 = max(row["f1"] for row in grid)
    chosen = min((row for row in grid if row["f1"] >= best_f1 - TIE), key=lambda row: (row["threshold"], -row["f1"]))
    boxes = found(chosen["threshold"], chosen["min_height"])
    pairs = [(b[i], t[j]) for b, t in zip(boxes, train_truth) for i, j in match_boxes(b, t, min_iou=0.3)]
    calibration = fit_box_calibration(pairs)
    kept = [without_others(b, others) for b, others in zip(boxes, other_truth)]
    return {
        "frames": len(numbers),
        "chosen": chosen,
        "calibration": asdict(calibration),
        "train_persons_calibrated": detection_f1([calibration.apply(b) for b in kept], train_truth),
        "grid": grid,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--every", type=int, default=4, help="use every N-th frame")
    args = parser.parse_args(argv)
    print(json.dumps(fit(args.every), indent=1))


if __name__ == "__main__":
    main()
