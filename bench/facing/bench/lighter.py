"""Issue 39's item 3, as ``docs/variants.md`` declares it: S, the detector at a smaller input where
the tracked people are tall, and L, BlazePose lite for small people.

    scripts/convert_blazepose lite /tmp/blazepose-lite.onnx
    python -m facing.bench --only lighter --lite-landmark-model /tmp/blazepose-lite.onnx   # about ten minutes

S: every eye-level training image detected by CenterNet at long sides 512 … 256; H_S, the tallness
S1 asks of the shortest person, is fitted there (its labelled people standing for a stream's
tracks), and the detector's time under the rule set against its time at 512. L: the eye-level
training set's people and the PETS train persons (labelled boxes) read by the served fusion with
BlazePose full and with lite; H_L fitted on them. Each choice is made on training data by the
declared rule; the dev set (and PETS val) are then measured once with what was chosen.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from facing.bench.eyelevel import Models, Persons, default_dir, load_sets, served_orientations, training_dir
from facing.core.boxes import iou_matrix
from facing.core.metrics import class_distance
from facing.model import pets
from facing.service.perception.bundled import BUNDLED_CENTERNET
from facing.service.perception.detectors.centernet import INPUT_SIDE, CenterNetDetector
from facing.service.perception.landmarks import BodyLandmarker

SMALLEST_SIDE = 256
SIDES = tuple(range(INPUT_SIDE, SMALLEST_SIDE - 1, -32))  # every side S1 may choose (multiples of 32, as the net takes them)
H_S_CANDIDATES = (48, 64, 80, 96, 128, 160)  # input pixels the shortest tracked person must keep
H_L_CANDIDATES = (80, 120, 160, 240)  # frame pixels below which lite reads a person
RECALL_SLACK = 0.005  # S: recall within half a point of 512's
S_TIME_SHARE = 0.85  # S1 kept at most at this share of the time at 512
TOP1_SLACK = 0.005  # L: fused top-1 with lite no more than half a point below full's
L_TIME_SHARE = 0.7  # L1 kept at most at this share of full's milliseconds a person
MATCH_IOU = 0.5


def side_for(shortest_px: float, long_side_px: int, tall_px: float) -> int:
    """S1's side: the smallest multiple of 32 from 256 to 512 at which a person ``shortest_px``
    tall in a frame whose long side is ``long_side_px`` is at least ``tall_px`` input pixels tall."""
    needed = tall_px * long_side_px / max(shortest_px, 1e-9)
    return int(min(INPUT_SIDE, max(SMALLEST_SIDE, 32 * math.ceil(needed / 32))))


def detections_by_side(
    persons: Persons, images: dict[str, NDArray[np.uint8]], detector: CenterNetDetector
) -> tuple[dict[int, NDArray[np.bool_]], dict[int, dict[str, float]]]:
    """For every side: which labelled persons a detection overlaps at IoU ≥ 0.5, and each image's
    detection milliseconds (the best of two runs, so a busy moment of the machine counts less)."""
    names = np.array(persons.image)
    found = {side: np.zeros(len(persons), dtype=bool) for side in SIDES}
    ms: dict[int, dict[str, float]] = {side: {} for side in SIDES}
    detector.detect(next(iter(images.values())))  # warm up
    for name in tqdm(dict.fromkeys(persons.image), desc="S: CenterNet at every side", unit="image", leave=False):
        index = np.flatnonzero(names == name)
        for side in SIDES:
            times = []
            for _ in range(2):
                started = time.perf_counter()
                boxes = detector.detect(images[name], side).boxes
                times.append((time.perf_counter() - started) * 1000)
            ms[side][name] = min(times)
            if len(boxes):
                found[side][index] = iou_matrix(persons.box[index], boxes).max(axis=1) >= MATCH_IOU
    return found, ms


def all_at(persons: Persons, side: int) -> dict[str, int]:
    """Every image at one side."""
    return dict.fromkeys(dict.fromkeys(persons.image), side)


def sides_under_rule(persons: Persons, images: dict[str, NDArray[np.uint8]], tall_px: float) -> dict[str, int]:
    """Each image's side under S1 with its labelled people as the tracks."""
    names = np.array(persons.image)
    return {
        name: side_for(float(persons.box[names == name, 3].min()), max(images[name].shape[:2]), tall_px)
        for name in dict.fromkeys(persons.image)
    }


def under_rule(
    persons: Persons, found: dict[int, NDArray[np.bool_]], ms: dict[int, dict[str, float]], sides: dict[str, int]
) -> dict[str, float]:
    """Recall and detection time when each image is detected at its side."""
    names = np.array(persons.image)
    hit = np.array([found[sides[name]][i] for i, name in enumerate(names)])
    return {
        "recall": float(hit.mean()),
        "detector ms an image": float(np.mean([ms[side][name] for name, side in sides.items()])),
        "images below 512": int(sum(side < INPUT_SIDE for side in sides.values())),
    }


def fit_s(persons: Persons, images: dict[str, NDArray[np.uint8]], detector: CenterNetDetector) -> dict[str, Any]:
    """S's fit on the training images, by the declared rule."""
    found, ms = detections_by_side(persons, images, detector)
    at_512 = under_rule(persons, found, ms, all_at(persons, INPUT_SIDE))
    rows = [{"H_S": "S0 (512)", **at_512}]
    rows += [{"H_S": f"all at {side}", **under_rule(persons, found, ms, all_at(persons, side))} for side in (448, 384, 320, 256)]
    candidates = {h: under_rule(persons, found, ms, sides_under_rule(persons, images, h)) for h in H_S_CANDIDATES}
    rows += [{"H_S": h, **row} for h, row in candidates.items()]
    fitted = next((h for h, row in candidates.items() if row["recall"] >= at_512["recall"] - RECALL_SLACK), None)
    time_share = None if fitted is None else candidates[fitted]["detector ms an image"] / at_512["detector ms an image"]
    return {
        "rows": rows,
        "H_S": fitted,
        "time share": time_share,
        "kept": fitted is not None and time_share is not None and time_share <= S_TIME_SHARE,
    }


def measure_s(persons: Persons, images: dict[str, NDArray[np.uint8]], detector: CenterNetDetector, tall_px: float) -> dict[str, Any]:
    """S1 against S0 on a measure-only set: recall and the detector's time."""
    found, ms = detections_by_side(persons, images, detector)
    at_512 = under_rule(persons, found, ms, all_at(persons, INPUT_SIDE))
    return {"S0": at_512, "S1": under_rule(persons, found, ms, sides_under_rule(persons, images, tall_px))}


# --- L: BlazePose lite for small people -------------------------------------------------------------


def pets_persons(split: pets.Split) -> tuple[Persons, dict[str, NDArray[np.uint8]]]:
    """A PETS split's labelled boxes as persons, each frame an image named by its number."""
    labels = pets.split_labels(pets.load_labels(), split)
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    persons = Persons(
        tuple(str(int(n)) for n in labels.frame),
        labels.box.astype(np.float64),
        labels.theta_deg.astype(np.float64),
        labels.label.astype(np.int64),
        np.ones(len(labels), dtype=np.bool_),
        tuple(f"pets-{split}" for _ in range(len(labels))),
    )
    return persons, {str(n): frame for n, frame in frames.items()}


def fused_classes(persons: Persons, images: dict[str, NDArray[np.uint8]], models: Models, estimate_view: bool) -> NDArray[np.int64]:
    """Each person's class as the service answers it (net, landmarks and fusion, labelled boxes)."""
    answers, _ = served_orientations(persons, images, models, estimate_view=estimate_view)
    return np.array([a.class_ for a in answers], dtype=np.int64)


def landmark_ms(persons: Persons, images: dict[str, NDArray[np.uint8]], landmarker: BodyLandmarker, limit: int = 300) -> float:
    """Milliseconds a person of one landmark pass (the first ``limit`` persons; best of two)."""
    names, boxes = persons.image[:limit], persons.box[:limit]
    landmarker.landmarks(images[names[0]], boxes[0])
    runs = []
    for _ in range(2):
        started = time.perf_counter()
        for name, box in zip(names, boxes):
            landmarker.landmarks(images[name], box)
        runs.append((time.perf_counter() - started) * 1000 / len(names))
    return min(runs)


def mixed(full: NDArray[np.int64], lite: NDArray[np.int64], heights: NDArray[np.float64], below_px: float) -> NDArray[np.int64]:
    """L1's classes: lite's for persons shorter than ``below_px``, full's for the rest."""
    return np.where(heights < below_px, lite, full)


def fit_l(sets: Sequence[tuple[Persons, NDArray[np.int64], NDArray[np.int64]]], full_ms: float, lite_ms: float) -> dict[str, Any]:
    """L's fit on the training persons of both sets together: (persons, full's classes, lite's)."""
    heights = np.concatenate([p.box[:, 3] for p, _, _ in sets])
    labels = np.concatenate([p.label for p, _, _ in sets])
    full = np.concatenate([f for _, f, _ in sets])
    lite = np.concatenate([li for _, _, li in sets])
    rows, fitted = [], None
    for below in H_L_CANDIDATES:
        small = heights < below
        full_top1 = float((full[small] == labels[small]).mean()) if small.any() else float("nan")
        lite_top1 = float((lite[small] == labels[small]).mean()) if small.any() else float("nan")
        rows.append({"H_L": below, "persons below": int(small.sum()), "full top-1": full_top1, "lite top-1": lite_top1})
        if small.any() and lite_top1 >= full_top1 - TOP1_SLACK:
            fitted = below
    share = lite_ms / full_ms
    return {
        "rows": rows,
        "H_L": fitted,
        "full ms": full_ms,
        "lite ms": lite_ms,
        "time share": share,
        "kept": fitted is not None and share <= L_TIME_SHARE,
    }


def scored(persons: Persons, classes: NDArray[np.int64]) -> dict[str, float]:
    return {
        "top-1": float((classes == persons.label).mean()),
        "within one": float((class_distance(classes, persons.label) <= 1).mean()),
    }


def bench_lighter(lite_model: Path | None) -> dict[str, Any]:
    started = time.perf_counter()
    detector = CenterNetDetector(BUNDLED_CENTERNET)
    train, train_images = load_sets([training_dir()])
    s = fit_s(train, train_images, detector)
    report: dict[str, Any] = {"lighter_s_fit": s["rows"], "lighter_notes": {k: v for k, v in s.items() if k != "rows"}}
    dev, dev_images = load_sets([default_dir()])
    if s["H_S"] is not None:
        report["lighter_s_dev"] = measure_s(dev, dev_images, detector, s["H_S"])
    if lite_model is not None:
        models = Models.bundled()
        lite_models = replace(models, landmarker=BodyLandmarker.load(lite_model))
        pets_train, pets_train_images = pets_persons("train")
        sets = []
        for persons, images, view in ((train, train_images, False), (pets_train, pets_train_images, True)):
            full_classes = fused_classes(persons, images, models, view)
            lite_classes = fused_classes(persons, images, lite_models, view)
            sets.append((persons, full_classes, lite_classes))
        full_ms = landmark_ms(pets_train, pets_train_images, models.landmarker)
        lite_ms = landmark_ms(pets_train, pets_train_images, lite_models.landmarker)
        fit = fit_l(sets, full_ms, lite_ms)
        report["lighter_l_fit"] = fit["rows"]
        report["lighter_notes"]["L"] = {k: v for k, v in fit.items() if k != "rows"}
        if fit["H_L"] is not None:
            measured = {}
            for name, (persons, images, view) in {
                "dev": (dev, dev_images, False),
                "PETS val": (*pets_persons("val"), True),
            }.items():
                full_classes = fused_classes(persons, images, models, view)
                lite_classes = fused_classes(persons, images, lite_models, view)
                measured[name] = {
                    "L0": scored(persons, full_classes),
                    "L1": scored(persons, mixed(full_classes, lite_classes, persons.box[:, 3], fit["H_L"])),
                }
            report["lighter_l_measured"] = measured
    report["lighter_notes"]["seconds"] = round(time.perf_counter() - started, 1)
    shown: dict[str, Any] = rounded(report)
    return shown


def rounded(value: Any) -> Any:
    """Shares to four places, milliseconds to one: what the tables show."""
    if isinstance(value, dict):
        return {k: round(v, 1) if isinstance(v, float) and "ms" in k else rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [rounded(v) for v in value]
    return round(value, 4) if isinstance(value, float) else value
