"""Issue 24's declared variants (``docs/variants.md``) on the eye-level dev set, each with its
full breakdown and the leave-one-source-out figure of the choice between them.

    python -m bench.variants [--mediapipe-python .venv-mediapipe/bin/python] [--json out.json]

The set is measure-only: the variants were declared before this ran and nothing here is fitted
to it. Every variant gets the labelled boxes and is the served fusion
(``pipeline.fused_orientation``) with one rule changed, so the numbers are the service's own.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.eyelevel import (
    Models,
    Persons,
    default_dir,
    landmark_readings,
    load_images,
    load_persons,
    mediapipe_thetas,
    net_probabilities,
)
from facing.core.metrics import class_distance
from facing.core.orientation import NUM_CLASSES, angle_from_probabilities, angle_to_class, circular_difference_deg
from facing.service.landmark_orientation import NET_MAX_HEIGHT_PX, fuse_landmarks
from facing.service.landmarks import BodyLandmarks

V1_PERSONS = 179  # the dev set's first version: its first rows (README)
HEIGHT_BANDS = ((0.0, 119.0, "≤ 119 px"), (119.0, 300.0, "120–300 px"), (300.0, float("inf"), "> 300 px"))
FALLBACK_CONFIDENCE = 0.5  # A3: fixed in docs/variants.md before the run, not fitted
TIE_POINTS = 0.005  # docs/variants.md: within half a point, the cheaper variant wins


@dataclass(frozen=True)
class Answers:
    """One route's answer per person: class (−1 for none), continuous angle (NaN for none) and
    the confidence the route states (its largest probability; NaN where it has none)."""

    predicted: NDArray[np.int64]
    angle_deg: NDArray[np.float64]
    confidence: NDArray[np.float64]

    @classmethod
    def of_probabilities(cls, probabilities: NDArray[np.floating]) -> Answers:
        p = np.asarray(probabilities, dtype=np.float64).reshape(-1, NUM_CLASSES)
        return cls(np.argmax(p, axis=1).astype(np.int64), angle_from_probabilities(p), p.max(axis=1))

    @classmethod
    def of_thetas(cls, thetas: Sequence[float | None]) -> Answers:
        angles = np.array([np.nan if t is None else t for t in thetas], dtype=np.float64)
        answered = ~np.isnan(angles)
        predicted = np.full(len(angles), -1, dtype=np.int64)
        predicted[answered] = angle_to_class(angles[answered])
        return cls(predicted, angles, np.full(len(angles), np.nan))

    def right(self, persons: Persons) -> NDArray[np.bool_]:
        return np.asarray(self.predicted == persons.label, dtype=np.bool_)


# --- The fusion rules of question A -----------------------------------------------------------


def net_counts(rule: str, height_px: float, landmarks: BodyLandmarks | None) -> bool:
    """Whether the net's probabilities are weighed in for this person under rule A1, A2 or A3."""
    seen = landmarks is not None and landmarks.theta_deg is not None
    if not seen:
        return True
    if rule == "A1":
        return height_px <= NET_MAX_HEIGHT_PX
    if rule == "A2":
        return False
    if rule == "A3":
        return height_px <= NET_MAX_HEIGHT_PX and landmarks is not None and landmarks.confidence < FALLBACK_CONFIDENCE
    raise ValueError(f"no fusion rule {rule!r}")


def fused(rule: str, net: NDArray[np.floating], boxes: NDArray[np.float64], landmarks: Sequence[BodyLandmarks]) -> NDArray[np.float64]:
    """Each person's fused probabilities as ``pipeline.fused_orientation`` makes them (no
    keypoints), with the net weighed in by ``rule``."""
    out = np.zeros((len(boxes), NUM_CLASSES))
    for i, (p, box, found) in enumerate(zip(net, boxes, landmarks)):
        height = float(box[3])
        probabilities = np.asarray(p, dtype=np.float64) if net_counts(rule, height, found) else np.full(NUM_CLASSES, 1 / NUM_CLASSES)
        if found.theta_deg is not None:
            probabilities = fuse_landmarks(probabilities, found.theta_deg, found.confidence, height)
        out[i] = probabilities
    return out


# --- The breakdown ----------------------------------------------------------------------------


def share(values: NDArray[np.bool_]) -> float | None:
    return round(float(np.mean(values)), 3) if len(values) else None


def breakdown(persons: Persons, answers: Answers) -> dict[str, Any]:
    """Everything issue 24 asks to see beside top-1."""
    label, predicted = persons.label, answers.predicted
    answered = predicted >= 0
    right = answered & (predicted == label)
    distance = np.where(answered, class_distance(np.where(answered, predicted, 0), label), NUM_CLASSES)
    recall = [float(np.mean(right[label == k])) if np.any(label == k) else np.nan for k in range(NUM_CLASSES)]
    errors = np.abs(circular_difference_deg(persons.theta_deg[answered], answers.angle_deg[answered]))
    v1 = np.arange(len(persons)) < V1_PERSONS
    heights = persons.box[:, 3]
    sources = np.array(persons.source)
    out: dict[str, Any] = {
        "persons": len(persons),
        "answered": share(answered),
        "top1": share(right),
        "within_one_class": share(distance <= 1),
        "balanced_accuracy": round(float(np.nanmean(recall)), 3),
        "mae_deg": round(float(np.mean(errors)), 1) if len(errors) else None,
        "top1_sure": share(right[persons.sure]),
        "top1_unsure": share(right[~persons.sure]),
        "top1_v1": share(right[v1]),
        "top1_v2": share(right[~v1]),
        "front_back_swaps": int(np.sum(distance == NUM_CLASSES // 2)),
        "recall_per_class": [None if np.isnan(r) else round(r, 3) for r in recall],
        "height_bands": {
            name: {"persons": int(np.sum(inside)), "top1": share(right[inside])}
            for low, high, name in HEIGHT_BANDS
            for inside in [(heights > low) & (heights <= high)]
        },
        "per_source": {
            str(source): {"persons": int(np.sum(sources == source)), "top1": share(right[sources == source])}
            for source in sorted(set(persons.source), key=lambda s: -int(np.sum(sources == s)))
        },
    }
    if not np.all(np.isnan(answers.confidence)):
        out["calibration"] = calibration(answers.confidence, right)
    return out


def calibration(confidence: NDArray[np.float64], right: NDArray[np.bool_]) -> list[dict[str, Any]]:
    """Accuracy by confidence decile: the persons sorted by the route's stated confidence, cut in
    ten equal groups, each group's mean confidence beside its accuracy."""
    order = np.argsort(confidence, kind="stable")
    return [
        {"confidence": round(float(np.mean(confidence[group])), 3), "top1": share(right[group]), "persons": len(group)}
        for group in np.array_split(order, 10)
        if len(group)
    ]


# --- Leave one source out ---------------------------------------------------------------------


def choose(right_by_variant: dict[str, NDArray[np.bool_]], inside: NDArray[np.bool_], cost_order: Sequence[str]) -> str:
    """The variant with the best top-1 over ``inside``; within ``TIE_POINTS`` of it, the cheapest
    (the earliest in ``cost_order``)."""
    accuracy = {name: float(np.mean(right[inside])) for name, right in right_by_variant.items()}
    best = max(accuracy.values())
    return next(name for name in cost_order if accuracy[name] >= best - TIE_POINTS)


def leave_one_source_out(persons: Persons, right_by_variant: dict[str, NDArray[np.bool_]], cost_order: Sequence[str]) -> dict[str, Any]:
    """The choice made on all sources, and the choice made without each source scored on it."""
    sources = np.array(persons.source)
    everyone = np.ones(len(persons), dtype=np.bool_)
    chosen = choose(right_by_variant, everyone, cost_order)
    right_out = np.zeros(len(persons), dtype=np.bool_)
    folds: dict[str, str] = {}
    for source in sorted(set(persons.source)):
        left_out = sources == source
        pick = choose(right_by_variant, ~left_out, cost_order)
        folds[source] = pick
        right_out[left_out] = right_by_variant[pick][left_out]
    return {
        "chosen": chosen,
        "chosen_top1": share(right_by_variant[chosen]),
        "loso_top1": share(right_out),
        "folds_choosing_it": sum(pick == chosen for pick in folds.values()),
        "folds": len(folds),
        "fold_choices": folds,
    }


# --- The run ----------------------------------------------------------------------------------


def run(mediapipe_python: str | None, directory: Path | None = None, progress: Callable[[str], None] = print) -> dict[str, Any]:
    directory = directory or default_dir()
    persons = load_persons(directory)
    images = load_images(directory, persons.image)
    models = Models.bundled()
    progress(f"{len(persons)} persons from {len(set(persons.source))} sources")
    net, _ = net_probabilities(persons, images, models.classifier)
    one_pass, one_ms = landmark_readings(persons, images, models.landmarker)
    progress(f"landmarks, one pass: {one_ms:.1f} ms a person")
    mirrored, mirrored_ms = mirror_readings(persons, images, models)
    progress(f"landmarks, mirror test: {mirrored_ms:.1f} ms a person")
    refined, refined_ms = landmark_readings(persons, images, models.landmarker, refine=True)
    progress(f"landmarks, refined: {refined_ms:.1f} ms a person")

    routes: dict[str, Answers] = {"net alone": Answers.of_probabilities(net)}
    for name, found in (("B1", one_pass), ("B2", mirrored), ("B3", refined)):
        routes[f"landmarks alone, {name}"] = Answers.of_thetas([f.theta_deg for f in found])
    # Question A with B1 in place, then question B with A's winner.
    for rule in ("A1", "A2", "A3"):
        routes[f"{rule} + B1"] = Answers.of_probabilities(fused(rule, net, persons.box, one_pass))
    question_a = leave_one_source_out(persons, {r: routes[f"{r} + B1"].right(persons) for r in ("A1", "A2", "A3")}, ("A1", "A2", "A3"))
    rule = question_a["chosen"]
    for name, found in (("B2", mirrored), ("B3", refined)):
        routes[f"{rule} + {name}"] = Answers.of_probabilities(fused(rule, net, persons.box, found))
    question_b = leave_one_source_out(persons, {b: routes[f"{rule} + {b}"].right(persons) for b in ("B1", "B2", "B3")}, ("B1", "B2", "B3"))
    report: dict[str, Any] = {
        "persons": len(persons),
        "sources": len(set(persons.source)),
        "ms_per_person": {"B1": round(one_ms, 1), "B2": round(mirrored_ms, 1), "B3": round(refined_ms, 1)},
        "question_a": question_a,
        "question_b": question_b,
    }
    report["pets_val"] = pets_val(models)
    if mediapipe_python:
        peer = mediapipe_thetas(mediapipe_python, persons, images, complexity=2)
        routes["MediaPipe heavy, joints rule"] = Answers.of_thetas(peer.joints)
        routes["MediaPipe heavy, shoulder line"] = Answers.of_thetas(peer.shoulders)
    report["routes"] = {name: breakdown(persons, answers) for name, answers in routes.items()}
    return report


def pets_val(models: Models) -> dict[str, Any]:
    """Question A's rules on the PETS val persons (labelled boxes, an elevated camera): what each
    costs or gains where the net was trained, beside the dev set's answer."""
    from facing.core.crop import cut_crops
    from facing.model import pets

    labels = pets.split_labels(pets.load_labels(), "val")
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    net = np.zeros((len(labels), NUM_CLASSES), dtype=np.float32)
    for number in np.unique(labels.frame):
        index = np.flatnonzero(labels.frame == number)
        net[index] = models.classifier.classify(cut_crops(frames[int(number)], labels.box[index], models.classifier.config))
    found = [models.landmarker.landmarks(frames[int(n)], box) for n, box in zip(labels.frame, labels.box)]
    out: dict[str, Any] = {"persons": len(labels)}
    for rule in ("A1", "A2", "A3"):
        predicted = np.argmax(fused(rule, net, labels.box.astype(np.float64), found), axis=1)
        out[rule] = {
            "top1": share(predicted == labels.label),
            "within_one_class": share(class_distance(predicted, labels.label) <= 1),
        }
    return out


def mirror_readings(persons: Persons, images: dict[str, NDArray[np.uint8]], models: Models) -> tuple[list[BodyLandmarks], float]:
    """The landmarks with the mirror test (B2), one call per person as the service makes them."""
    import time

    started = time.perf_counter()
    found = [models.landmarker.landmarks(images[name], box, mirror=True) for name, box in zip(persons.image, persons.box)]
    return found, (time.perf_counter() - started) * 1000 / max(1, len(persons))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.variants", description=__doc__.splitlines()[0])
    parser.add_argument("--mediapipe-python", help="the MediaPipe venv's python (scripts/mediapipe-venv), for MediaPipe heavy's rows")
    parser.add_argument("--json", type=Path, help="write the report here too")
    args = parser.parse_args(argv)
    report = run(args.mediapipe_python, progress=lambda line: print(line, file=sys.stderr))
    text = json.dumps(report, indent=1, ensure_ascii=False)
    if args.json:
        args.json.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
