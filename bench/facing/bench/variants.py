"""Issue 24's declared variants (``docs/variants.md``) on the eye-level dev set, each with its
full breakdown and the leave-one-source-out figure of the choice between them.

    python -m facing.bench.variants [--mediapipe-python .venv-mediapipe/bin/python] [--heavy-landmark-model blazepose-heavy.onnx]
                             [--json out.json]

The set is measure-only: the variants were declared before this ran and nothing here is fitted
to it. Every variant gets the labelled boxes and is the served fusion
(``pipeline.fused_orientation``) with one rule changed, so the numbers are the service's own.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.bench.eyelevel import (
    Models,
    Persons,
    classes_and_angles,
    classes_of_thetas,
    default_dir,
    landmark_readings,
    load_images,
    load_persons,
    mediapipe_thetas,
    net_probabilities,
    scores,
    served_orientations,
)
from facing.bench.faces import FaceDetector, face_turned_theta, head_square
from facing.core.metrics import class_distance
from facing.core.orientation import (
    BLAZEPOSE_HIPS,
    BLAZEPOSE_SHOULDERS,
    CAMERA_AHEAD_Z_UP,
    NUM_CLASSES,
    angle_to_class,
    circular_difference_deg,
    optical_to_z_up,
    shoulder_theta,
    theta_from_facing,
)
from facing.service.perception.landmark_orientation import NET_MAX_HEIGHT_PX, fuse_landmarks
from facing.service.perception.landmarks import BodyLandmarker, BodyLandmarks, mirrored_mean

V1_PERSONS = 179  # the dev set's first version: its first rows (README)
HEIGHT_BANDS = ((0.0, 119.0, "≤ 119 px"), (119.0, 300.0, "120–300 px"), (300.0, float("inf"), "> 300 px"))
FALLBACK_CONFIDENCE = 0.5  # A3: fixed in docs/variants.md before the run, not fitted
TIE_POINTS = 0.005  # docs/variants.md: within half a point, the cheaper variant wins
SERVED = "the default route, as served (analyse_frame on the boxes)"
MEDIAPIPE_SHOULDERS = "MediaPipe heavy, shoulder line"
MEDIAPIPE_JOINTS = "MediaPipe heavy, joints rule"


@dataclass(frozen=True)
class Answers:
    """One route's answer per person: class (−1 for none), continuous angle (NaN for none) and
    the confidence the route states (its largest probability; NaN where it has none)."""

    predicted: NDArray[np.int64]
    angle_deg: NDArray[np.float64]
    confidence: NDArray[np.float64]

    @classmethod
    def of_probabilities(cls, probabilities: NDArray[np.floating]) -> Answers:
        predicted, angles = classes_and_angles(probabilities)
        return cls(predicted, angles, np.asarray(probabilities, dtype=np.float64).reshape(-1, NUM_CLASSES).max(axis=1))

    @classmethod
    def of_thetas(cls, thetas: Sequence[float | None]) -> Answers:
        predicted, angles = classes_of_thetas(list(thetas))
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
    """Everything issue 24 asks to see beside top-1 (``eyelevel.scores``'s measures, then the splits)."""
    label, predicted = persons.label, answers.predicted
    measured = scores(predicted, answers.angle_deg, label, persons.theta_deg, persons.sure)
    answered = predicted >= 0
    right = answered & (predicted == label)
    distance = np.where(answered, class_distance(np.where(answered, predicted, 0), label), NUM_CLASSES)
    v1 = np.arange(len(persons)) < V1_PERSONS
    heights = persons.box[:, 3]
    sources = np.array(persons.source)
    out: dict[str, Any] = {
        "persons": len(persons),
        "answered": round(measured.answered, 3),
        "top1": round(measured.top1, 3),
        "within_one_class": round(measured.within_one_class, 3),
        "balanced_accuracy": round(measured.balanced_accuracy, 3),
        "mae_deg": None if np.isnan(measured.mae_deg) else round(measured.mae_deg, 1),
        "top1_sure": round(measured.top1_sure, 3),
        "top1_unsure": share(right[~persons.sure]),
        "top1_v1": share(right[v1]),
        "top1_v2": share(right[~v1]),
        "front_back_swaps": int(np.sum(distance == NUM_CLASSES // 2)),
        "recall_per_class": [None if np.isnan(r) else round(float(r), 3) for r in measured.recall],
        "height_bands": {
            name: {"persons": int(np.sum(inside)), "top1": share(right[inside])}
            for low, high, name in HEIGHT_BANDS
            for inside in [(heights > low) & (heights <= high)]
        },
        "per_source": {
            str(source): {"persons": int(np.sum(sources == source)), "top1": share(right[sources == source])}
            for source in sorted(set(persons.source), key=lambda s: (-int(np.sum(sources == s)), s))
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


def run(
    mediapipe_python: str | None,
    directory: Path | None = None,
    progress: Callable[[str], None] = print,
    heavy_landmark_model: Path | None = None,
    face_model: Path | None = None,
) -> dict[str, Any]:
    directory = directory or default_dir()
    persons = load_persons(directory)
    images = load_images(directory, persons.image)
    models = Models.bundled()
    progress(f"{len(persons)} persons from {len(set(persons.source))} sources")
    net, _ = net_probabilities(persons, images, models.classifier)
    one_pass, one_ms = landmark_readings(persons, images, models.landmarker)
    progress(f"landmarks, one pass: {one_ms:.1f} ms a person")
    mirrored, mirrored_ms = landmark_readings(persons, images, models.landmarker, mirror=True)
    progress(f"landmarks, mirror test: {mirrored_ms:.1f} ms a person")
    refined, refined_ms = landmark_readings(persons, images, models.landmarker, refine=True)
    progress(f"landmarks, refined: {refined_ms:.1f} ms a person")

    served, served_ms = served_orientations(persons, images, models)
    progress(f"the default route as served (analyse_frame): {served_ms:.1f} ms a person")
    routes: dict[str, Answers] = {
        SERVED: Answers(
            np.array([o.class_ for o in served], dtype=np.int64),
            np.array([o.continuous_deg for o in served], dtype=np.float64),
            np.array([max(o.probabilities) for o in served], dtype=np.float64),
        ),
        "net alone": Answers.of_probabilities(net),
    }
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
    train, train_theta = pets_train_readings(models)  # D's fit and E's training both read them
    coefficients, readings = pets_train_correction(train, train_theta)
    progress(f"D2 fitted on {readings} PETS train readings: {np.round(coefficients, 2).tolist()}")
    corrected = [f if f.theta_deg is None else replace(f, theta_deg=side_corrected(f.theta_deg, coefficients)) for f in one_pass]
    routes["landmarks alone, D2"] = Answers.of_thetas([f.theta_deg for f in corrected])
    routes[f"{rule} + B1 + D2"] = Answers.of_probabilities(fused(rule, net, persons.box, corrected))
    question_d = leave_one_source_out(
        persons, {"D1": routes[f"{rule} + B1"].right(persons), "D2": routes[f"{rule} + B1 + D2"].right(persons)}, ("D1", "D2")
    )
    rendered, rendered_theta = rendered_readings(models)
    progress(f"E2: {len(rendered)} rendered people read, {sum(f.theta_deg is not None for f in rendered)} with a θ")
    head = fit_head([*rendered, *train], np.r_[rendered_theta, train_theta])
    routes[f"{rule} + B1 + E2"] = Answers.of_probabilities(head_fused(head, net, one_pass))
    question_e = leave_one_source_out(
        persons, {"E1": routes[f"{rule} + B1"].right(persons), "E2": routes[f"{rule} + B1 + E2"].right(persons)}, ("E1", "E2")
    )
    report: dict[str, Any] = {
        "persons": len(persons),
        "served_ms_per_person": round(served_ms, 1),
        "question_e": {**question_e, "rendered_people": len(rendered), "pets_train_readings": len(train)},
        "question_d": {**question_d, "coefficients_deg": [round(float(c), 3) for c in coefficients], "pets_train_readings": readings},
        "sources": len(set(persons.source)),
        "ms_per_person": {"B1": round(one_ms, 1), "B2": round(mirrored_ms, 1), "B3": round(refined_ms, 1)},
        "question_a": question_a,
        "question_b": question_b,
    }
    heavy = None if heavy_landmark_model is None else BodyLandmarker.load(heavy_landmark_model)
    if heavy is not None:
        heavy_pass, heavy_ms = landmark_readings(persons, images, heavy)
        progress(f"F2: BlazePose heavy, {heavy_ms:.1f} ms a person")
        both = [mirrored_mean(f, h) for f, h in zip(one_pass, heavy_pass)]
        routes["landmarks alone, F2"] = Answers.of_thetas([f.theta_deg for f in heavy_pass])
        routes[f"{rule} + B1 + F2"] = Answers.of_probabilities(fused(rule, net, persons.box, heavy_pass))
        routes[f"{rule} + B1 + F3"] = Answers.of_probabilities(fused(rule, net, persons.box, both))
        question_f = leave_one_source_out(
            persons,
            {"F1": routes[f"{rule} + B1"].right(persons), **{f: routes[f"{rule} + B1 + {f}"].right(persons) for f in ("F2", "F3")}},
            ("F1", "F2", "F3"),
        )
        ms_f = {"F1": round(one_ms, 1), "F2": round(heavy_ms, 1), "F3": round(one_ms + heavy_ms, 1)}
        report["question_f"] = {**question_f, "ms_per_person": ms_f}
    faces = None if face_model is None else FaceDetector.load(face_model)
    if faces is not None:
        scored_faces, face_ms = face_scores(persons, images, one_pass, faces)
        progress(f"G: faces in {sum(s >= 0.5 for s, _ in scored_faces)} of {len(persons)} head squares, {face_ms:.1f} ms a person")
        for name, converse in (("G2", False), ("G3", True)):
            turned = face_turned(one_pass, scored_faces, converse)
            routes[f"{rule} + B1 + {name}"] = Answers.of_probabilities(fused(rule, net, persons.box, turned))
        question_g = leave_one_source_out(
            persons,
            {"G1": routes[f"{rule} + B1"].right(persons), **{g: routes[f"{rule} + B1 + {g}"].right(persons) for g in ("G2", "G3")}},
            ("G1", "G2", "G3"),
        )
        report["question_g"] = {**question_g, "face_ms_per_person": round(face_ms, 1)}
    report["pets_val"] = pets_val(models, heavy, faces)
    if mediapipe_python:
        peer = mediapipe_thetas(mediapipe_python, persons, images, complexity=2)
        routes[MEDIAPIPE_JOINTS] = Answers.of_thetas(peer.joints)
        routes[MEDIAPIPE_SHOULDERS] = Answers.of_thetas(peer.shoulders)
    report["routes"] = {name: breakdown(persons, answers) for name, answers in routes.items()}
    return report


# --- Question D: a side-view correction fitted on the PETS train persons ----------------------


def side_terms(theta_deg: NDArray[np.floating]) -> NDArray[np.float64]:
    t = np.radians(np.asarray(theta_deg, dtype=np.float64))
    return np.stack([np.sin(t), np.cos(t), np.sin(2 * t), np.cos(2 * t)], axis=-1)


def fit_side_correction(
    measured_deg: NDArray[np.floating], true_deg: NDArray[np.floating], weights: NDArray[np.floating]
) -> NDArray[np.float64]:
    """D2's four numbers: least squares of the wrapped error (truth − measured, degrees) on
    sin θ, cos θ, sin 2θ, cos 2θ of the measured θ, each reading weighed by ``weights``."""
    error = circular_difference_deg(np.asarray(true_deg, dtype=np.float64), np.asarray(measured_deg, dtype=np.float64))
    root = np.sqrt(np.asarray(weights, dtype=np.float64))
    coefficients, *_ = np.linalg.lstsq(side_terms(measured_deg) * root[:, None], error * root, rcond=None)
    return np.asarray(coefficients, dtype=np.float64)


def side_corrected(theta_deg: float, coefficients: NDArray[np.float64]) -> float:
    return float((theta_deg + side_terms(np.array([theta_deg]))[0] @ coefficients) % 360.0)


def pets_train_correction(found: Sequence[BodyLandmarks], truth: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
    """D2 fitted on the PETS train persons' landmarks (every box), and how many readings it used."""
    seen = [i for i, f in enumerate(found) if f.theta_deg is not None]
    measured = np.array([found[i].theta_deg for i in seen], dtype=np.float64)
    weights = np.array([found[i].confidence for i in seen], dtype=np.float64)
    return fit_side_correction(measured, truth[seen], weights), len(seen)


# --- Question E: a head over more landmark cues, trained on rendered people and PETS train -----

RENDERED_PEOPLE, RENDER_SEED = 3000, 24


def nose_theta(world: NDArray[np.float64]) -> float | None:
    """θ of the nose's bearing from the shoulders' midpoint on the ground plane (where the head points)."""
    z_up = optical_to_z_up(world)
    middle = z_up[list(BLAZEPOSE_SHOULDERS)].mean(axis=0)
    bearing = z_up[0] - middle
    if float(np.hypot(bearing[0], bearing[1])) < 1e-3:
        return None
    return float(theta_from_facing(middle[:2], bearing[:2], CAMERA_AHEAD_Z_UP[:2]))


def landmark_features(found: BodyLandmarks) -> NDArray[np.float64]:
    """E2's twelve numbers for one person's landmarks (zeros for an angle there is none of)."""

    def circle(theta: float | None) -> list[float]:
        return [0.0, 0.0] if theta is None else [math.sin(math.radians(theta)), math.cos(math.radians(theta))]

    v = found.visibility
    return np.array(
        [
            *circle(found.theta_deg),
            *circle(shoulder_theta(found.world, BLAZEPOSE_HIPS)),
            *circle(nose_theta(found.world)),
            v[0],
            v[11],
            v[12],
            v[23],
            v[24],
            found.presence,
        ],
        dtype=np.float64,
    )


def rendered_readings(models: Models, n: int = RENDERED_PEOPLE, seed: int = RENDER_SEED) -> tuple[list[BodyLandmarks], NDArray[np.float64]]:
    """``n`` people from the synthetic renderer, each read by the bundled BlazePose on their tight box, and their θ."""
    from facing.core.config import ModelConfig
    from facing.model.synth.generate import CHUNK, Generator
    from facing.model.synth.style import DEFAULT_STYLE, STYLES

    generator = Generator(ModelConfig(), STYLES[DEFAULT_STYLE])
    found, thetas = [], []
    for start in range(0, n, CHUNK):
        for person in generator.frames(seed, list(range(start, min(n, start + CHUNK)))):
            found.append(models.landmarker.landmarks(person.frame, person.box))
            thetas.append(person.theta_deg)
    return found, np.array(thetas, dtype=np.float64)


def fit_head(readings: Sequence[BodyLandmarks], theta_deg: NDArray[np.float64]) -> Any:
    """E2: scikit-learn's multinomial logistic regression (its defaults) over standardised features."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    seen = [i for i, f in enumerate(readings) if f.theta_deg is not None]
    features = np.stack([landmark_features(readings[i]) for i in seen])
    head = make_pipeline(StandardScaler(), LogisticRegression(max_iter=5000))
    head.fit(features, angle_to_class(theta_deg[seen]))
    if list(head.classes_) != list(range(NUM_CLASSES)):
        raise ValueError(f"the head's training set lacks classes: it has {list(head.classes_)}")
    return head


def head_fused(head: Any, net: NDArray[np.floating], readings: Sequence[BodyLandmarks]) -> NDArray[np.float64]:
    """E2's answer: the head's probabilities where the landmarks answer, the net's elsewhere (A2)."""
    out = np.asarray(net, dtype=np.float64).copy()
    seen = [i for i, f in enumerate(readings) if f.theta_deg is not None]
    if seen:
        out[seen] = head.predict_proba(np.stack([landmark_features(readings[i]) for i in seen]))
    return out


def pets_train_readings(models: Models) -> tuple[list[BodyLandmarks], NDArray[np.float64]]:
    from facing.model import pets

    labels = pets.split_labels(pets.load_labels(), "train")
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    return [models.landmarker.landmarks(frames[int(n)], box) for n, box in zip(labels.frame, labels.box)], labels.theta_deg


def pets_val(models: Models, heavy: BodyLandmarker | None = None, faces: FaceDetector | None = None) -> dict[str, Any]:
    """Question A's rules on the PETS val persons (labelled boxes, an elevated camera): what each
    costs or gains where the net was trained, beside the dev set's answer; with ``heavy``,
    question F's variants under the rule served there (A1)."""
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

    def scored(rule: str, readings: Sequence[BodyLandmarks]) -> dict[str, float | None]:
        predicted = np.argmax(fused(rule, net, labels.box.astype(np.float64), readings), axis=1)
        return {"top1": share(predicted == labels.label), "within_one_class": share(class_distance(predicted, labels.label) <= 1)}

    for rule in ("A1", "A2", "A3"):
        out[rule] = scored(rule, found)
    if heavy is not None:
        found_heavy = [heavy.landmarks(frames[int(n)], box) for n, box in zip(labels.frame, labels.box)]
        out["A1 + F2"] = scored("A1", found_heavy)
        out["A1 + F3"] = scored("A1", [mirrored_mean(f, h) for f, h in zip(found, found_heavy)])
    if faces is not None:
        boxes = labels.box.astype(np.float64)
        scored_faces = [face_score(frames[int(n)], f, box, faces) for n, f, box in zip(labels.frame, found, boxes)]
        out["A1 + G2"] = scored("A1", face_turned(found, scored_faces, converse=False))
        out["A1 + G3"] = scored("A1", face_turned(found, scored_faces, converse=True))
    return out


# --- Question G: the face says which side is the front ----------------------------------------


def face_score(image: NDArray[np.uint8], found: BodyLandmarks, box: NDArray[np.floating], faces: FaceDetector) -> tuple[float, float]:
    """The best face's score in the person's head square, and the square's side (0, 0 without a θ)."""
    if found.theta_deg is None:
        return 0.0, 0.0
    square = head_square(found.image_xy, float(box[3]))
    return faces.best_face(image, square).score, square.side


def face_scores(
    persons: Persons, images: dict[str, NDArray[np.uint8]], readings: Sequence[BodyLandmarks], faces: FaceDetector
) -> tuple[list[tuple[float, float]], float]:
    """Each person's ``face_score``, and the milliseconds per person."""
    started = time.perf_counter()
    out = [face_score(images[name], found, box, faces) for name, found, box in zip(persons.image, readings, persons.box)]
    return out, (time.perf_counter() - started) * 1000 / max(1, len(persons))


def face_turned(readings: Sequence[BodyLandmarks], scored: Sequence[tuple[float, float]], converse: bool) -> list[BodyLandmarks]:
    """G2 (``converse`` False) or G3: each reading's θ as ``faces.face_turned_theta`` turns it."""
    return [
        f if f.theta_deg is None else replace(f, theta_deg=face_turned_theta(f.theta_deg, score, side, converse))
        for f, (score, side) in zip(readings, scored)
    ]


# --- The targets ----------------------------------------------------------------------------

# Issue 24's targets on the whole dev set, labelled boxes, default settings (its section in
# docs/benchmarks.md judges the default route by them).
TARGETS = {
    "top1": 0.76,
    "within_one_class": 0.96,
    "balanced_accuracy": 0.70,
    "mae_deg": 17.0,
    "top1_sure": 0.85,
    "small_top1": 0.75,
    "source_top1": 0.55,
    "loso_gap": 0.03,
    "v2_lead_over_mediapipe": 0.10,
}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m facing.bench.variants", description=__doc__.splitlines()[0])
    parser.add_argument("--mediapipe-python", help="the MediaPipe venv's python (scripts/mediapipe-venv), for MediaPipe heavy's rows")
    parser.add_argument(
        "--heavy-landmark-model", type=Path, help="BlazePose heavy as ONNX (scripts/convert_blazepose heavy PATH), for question F's rows"
    )
    parser.add_argument("--face-model", type=Path, help="BlazeFace as ONNX (scripts/convert_blazeface PATH), for question G's rows")
    parser.add_argument("--json", type=Path, help="write the report here too")
    args = parser.parse_args(argv)
    report = run(
        args.mediapipe_python,
        progress=lambda line: print(line, file=sys.stderr),
        heavy_landmark_model=args.heavy_landmark_model,
        face_model=args.face_model,
    )
    text = json.dumps(report, indent=1, ensure_ascii=False)
    if args.json:
        args.json.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
