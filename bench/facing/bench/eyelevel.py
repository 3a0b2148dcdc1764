"""Orientation on the eye-level dev set: the net, MoveNet's keypoints, the 3D landmarks, the
fusions as served, and MediaPipe Pose (full and heavy), all on the same labelled boxes.

    python -m facing.bench --only eyelevel [--mediapipe-python .venv-mediapipe/bin/python]

The set (``../shared/data/eyelevel-dev``, or ``FACING_EYELEVEL_DIR``) is for measuring only:
nothing here fits anything to it. Every route gets the labelled boxes. The fused routes are the
served path itself: ``pipeline.analyse_frame`` on each image with its labelled boxes as
``KnownBoxes`` and a ``LandmarkPass`` over all of them (with MoveNet's refined keypoints given
beside the boxes for the route that weighs them in), so what is measured is what is served. A
route that gives no answer for a person (no keypoints, no torso, no pose) counts as wrong in
top-1, within one class, balanced accuracy and per-class recall, which are all over every
person; the continuous angle's mean error is over the persons answered. MediaPipe runs in its
own interpreter (``bench/facing/bench/mediapipe_peer.py``) and its world landmarks are read by two rules,
orientation.md's joints rule and the shoulder line the service reads its own landmarks by; its
heavy landmark model is not in the wheel, so it is fetched from the npm package
``@mediapipe/pose`` once and copied into that venv's ``mediapipe`` package.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
import subprocess
import tarfile
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.core.classifier import OrientationClassifier
from facing.core.crop import cut_crops
from facing.core.metrics import class_distance, confusion_matrix
from facing.core.orientation import (
    CLASS_WIDTH_DEG,
    NUM_CLASSES,
    angle_from_probabilities,
    angle_to_class,
    circular_difference_deg,
    class_to_angle,
)
from facing.model.dataset import cache_dir
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE, BUNDLED_HEAD, BUNDLED_MODEL, BUNDLED_MOVENET
from facing.service.perception.detectors.movenet import MoveNetDetector
from facing.service.perception.head import OrientationHead
from facing.service.perception.keypoint_orientation import REFINED_KAPPA, keypoint_theta
from facing.service.perception.landmark_orientation import NET_MAX_HEIGHT_PX
from facing.service.perception.landmarks import BodyLandmarker, BodyLandmarks
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, Orientation, analyse_frame

REPO = Path(__file__).resolve().parents[3]
NET_PASSES = 5  # timed passes of the net over the set; its time is their median
PEER_CONTEXT = 1.2  # MediaPipe's crops: a square of this many times the box's longer side
PEER_SIZE = 256
MEDIAPIPE_POSE_NPM = "@mediapipe/pose@0.5.1675469404"
HEAVY_MODEL = "pose_landmark_heavy.tflite"
HEAVY_SHA256 = "59e42d71bcd44cbdbabc419f0ff76686595fd265419566bd4009ef703ea8e1fe"
# The eye-level issue's targets for the fused route.
TARGET_TOP1, TARGET_WITHIN_ONE, TARGET_MAE_DEG = 0.75, 0.95, 20.0
LABEL_PRECISION_DEG = 15.0  # the set's README: θ judged by eye to about 15°

# The routes by id, each with its description; the first judged one is the route chosen for serving.
NET_ROUTE, MOVENET_ROUTE, LANDMARKS_ROUTE, LANDMARKS_REFINED_ROUTE = "net", "movenet", "landmarks", "landmarks-refined"
SERVED_ROUTE, SERVED_REFINED_ROUTE, WITH_KEYPOINTS_ROUTE = "served", "served-refined", "served-keypoints"
HEAD_ROUTE = "served-with-head"
ROUTES: dict[str, str] = {
    NET_ROUTE: "the bundled net alone (crops of the boxes, one batch per image)",
    MOVENET_ROUTE: "MoveNet keypoints alone (each person's own crop, as --detectors.movenet.refine-people)",
    LANDMARKS_ROUTE: "3D landmarks alone (bundled BlazePose full, ONNX; shoulder-line θ of the world landmarks)",
    LANDMARKS_REFINED_ROUTE: "3D landmarks alone, refined (two passes, --landmarks.refine)",
    SERVED_ROUTE: "fused, as served: net + 3D landmarks (analyse_frame on the boxes, landmarks for all, keypoints off)",
    HEAD_ROUTE: "the served route with the learned head pooled in (--landmarks.head true; issue 37)",
    SERVED_REFINED_ROUTE: "fused, as served: net + 3D landmarks, refined (analyse_frame, --landmarks.refine)",
    WITH_KEYPOINTS_ROUTE: f"fused, as served: net + 3D landmarks + refined MoveNet keypoints (analyse_frame, κ = {REFINED_KAPPA:g})",
}
JUDGED_ROUTES = (SERVED_ROUTE, WITH_KEYPOINTS_ROUTE)
# MediaPipe's routes are mediapipe-{full,heavy}-{rule}, by one of these rules.
PEER_RULES: dict[str, str] = {"joints": "orientation.md's joints rule (neck and hips)", "shoulders": "the shoulder line, as ours"}


def peer_route(model: str, rule: str) -> str:
    return f"mediapipe-{model}-{rule}"


def is_peer(route: str, model: str | None = None) -> bool:
    return route.startswith("mediapipe-") and (model is None or route.startswith(f"mediapipe-{model}-"))


Thetas = list[float | None]


def default_dir() -> Path:
    """``FACING_EYELEVEL_DIR`` or ``../shared/data/eyelevel-dev`` beside the repository."""
    env = os.environ.get("FACING_EYELEVEL_DIR")
    return Path(env) if env else REPO.parent / "shared" / "data" / "eyelevel-dev"


def training_dir() -> Path:
    """``FACING_EYELEVEL_TRAIN_DIR`` or ``../shared/data/eyelevel-train`` beside the repository: the
    eye-level people one may train, fit, calibrate and choose on (leave-one-source-out)."""
    env = os.environ.get("FACING_EYELEVEL_TRAIN_DIR")
    return Path(env) if env else REPO.parent / "shared" / "data" / "eyelevel-train"


@dataclass(frozen=True)
class Persons:
    """The labelled persons, one entry each."""

    image: tuple[str, ...]
    box: NDArray[np.float64]  # N × [x, y, w, h], pixels of the image
    theta_deg: NDArray[np.float64]
    label: NDArray[np.int64]  # class8
    sure: NDArray[np.bool_]
    source: tuple[str, ...] = ()  # where each image came from (labels.csv's ``source``); empty where not known

    def __len__(self) -> int:
        return len(self.image)

    def subset(self, index: Sequence[int] | NDArray[np.int64]) -> Persons:
        chosen = np.asarray(index, dtype=np.int64)
        return Persons(
            tuple(self.image[i] for i in chosen),
            self.box[chosen],
            self.theta_deg[chosen],
            self.label[chosen],
            self.sure[chosen],
            tuple(self.source[i] for i in chosen) if self.source else (),
        )


def load_persons(directory: Path) -> Persons:
    with (directory / "labels.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    persons = Persons(
        tuple(r["image"] for r in rows),
        np.array([[float(r[k]) for k in "xywh"] for r in rows], dtype=np.float64).reshape(-1, 4),
        np.array([float(r["angle_deg"]) for r in rows], dtype=np.float64),
        np.array([int(r["class8"]) for r in rows], dtype=np.int64),
        np.array([r["confidence"] == "sure" for r in rows], dtype=np.bool_),
        tuple(r.get("source") or "" for r in rows),
    )
    wrong = np.flatnonzero(angle_to_class(persons.theta_deg) != persons.label)
    if len(wrong):
        raise ValueError(f"{directory / 'labels.csv'}: class8 is not the class of angle_deg in rows {list(wrong + 2)}")
    return persons


def load_sets(directories: Sequence[Path]) -> tuple[Persons, dict[str, NDArray[np.uint8]]]:
    """Any number of sets in this format (``labels.csv`` and ``images/``) as one: each person's image
    named by its path, so that two sets' same-named images stay apart; each source by its set's own name."""
    parts = [(load_persons(d), d) for d in directories]
    persons = Persons(
        tuple(str(d / "images" / name) for p, d in parts for name in p.image),
        np.concatenate([p.box for p, _ in parts]).reshape(-1, 4),
        np.concatenate([p.theta_deg for p, _ in parts]),
        np.concatenate([p.label for p, _ in parts]),
        np.concatenate([p.sure for p, _ in parts]),
        tuple(source or d.name for p, d in parts for source in (p.source or ("",) * len(p))),
    )
    images = {str(d / "images" / k): v for p, d in parts for k, v in load_images(d, p.image).items()}
    return persons, images


def load_images(directory: Path, names: Sequence[str]) -> dict[str, NDArray[np.uint8]]:
    """Each named image once, RGB."""
    images: dict[str, NDArray[np.uint8]] = {}
    for name in dict.fromkeys(names):
        bgr = cv2.imread(str(directory / "images" / name), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(directory / "images" / name)
        images[name] = np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    return images


# --- The measures -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Scores:
    answered: float  # share of the persons with an answer
    top1: float  # over all persons; unanswered are wrong
    within_one_class: float  # over all persons; unanswered are wrong
    balanced_accuracy: float  # mean recall over the classes that have persons
    recall: NDArray[np.float64]  # 8 per-class recalls (NaN for a class without persons)
    mae_deg: float  # mean |θ − continuous angle| over the answered (NaN if none)
    top1_sure: float  # top-1 over the 'sure' labels, unanswered wrong


def classes_and_angles(probabilities: NDArray[np.floating]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """A route with probabilities: its class (argmax) and continuous angle (their circular mean)."""
    p = np.asarray(probabilities, dtype=np.float64).reshape(-1, NUM_CLASSES)
    return np.asarray(np.argmax(p, axis=1), dtype=np.int64), angle_from_probabilities(p)


def classes_of_thetas(thetas: Thetas) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """A route with an angle or none per person: its class (−1 where none) and the angle (NaN)."""
    angles = np.array([np.nan if t is None else t for t in thetas], dtype=np.float64)
    answered = ~np.isnan(angles)
    classes = np.full(len(angles), -1, dtype=np.int64)
    classes[answered] = angle_to_class(angles[answered])
    return classes, angles


def scores(
    predicted: NDArray[np.int64],
    angle_deg: NDArray[np.float64],
    label: NDArray[np.int64],
    theta_deg: NDArray[np.float64],
    sure: NDArray[np.bool_],
) -> Scores:
    """The measures of one route; ``predicted`` is −1 and ``angle_deg`` NaN where it gave no answer."""
    predicted, label = np.asarray(predicted, dtype=np.int64), np.asarray(label, dtype=np.int64)
    answered = predicted >= 0
    right = answered & (predicted == label)
    near = answered & (class_distance(np.where(answered, predicted, 0), label) <= 1)
    matrix = confusion_matrix(predicted[answered], label[answered])
    counts = np.bincount(label, minlength=NUM_CLASSES)
    with np.errstate(invalid="ignore", divide="ignore"):
        recall = np.where(counts > 0, np.diag(matrix) / counts, np.nan)
    errors = np.abs(circular_difference_deg(np.asarray(theta_deg)[answered], np.asarray(angle_deg)[answered]))
    sure = np.asarray(sure, dtype=np.bool_)
    return Scores(
        answered=float(np.mean(answered)),
        top1=float(np.mean(right)),
        within_one_class=float(np.mean(near)),
        balanced_accuracy=float(np.nanmean(recall)),
        recall=np.asarray(recall, dtype=np.float64),
        mae_deg=float(np.mean(errors)) if len(errors) else float("nan"),
        top1_sure=float(np.mean(right[sure])) if sure.any() else float("nan"),
    )


def row(route: str, s: Scores, ms_per_person: float | None, description: str | None = None) -> dict[str, Any]:
    """One table row, rounded as the other tables are: the route's id, its description, its scores."""
    return {
        "route": route,
        "description": description or ROUTES[route],
        "answered": round(s.answered, 3),
        "top-1 (all)": round(s.top1, 3),
        "within one class (all)": round(s.within_one_class, 3),
        "balanced accuracy": round(s.balanced_accuracy, 3),
        "recall per class 0…7 (%)": " ".join("–" if np.isnan(r) else f"{100 * r:.0f}" for r in s.recall),
        "MAE continuous (°, answered)": None if np.isnan(s.mae_deg) else round(s.mae_deg, 1),
        "top-1 (sure labels)": round(s.top1_sure, 3),
        "ms per person": None if ms_per_person is None else round(ms_per_person, 2),
    }


def classes_of_orientations(orientations: Sequence[Orientation]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """A served route: each person's class and continuous angle as the service answers them."""
    return (
        np.array([o.class_ for o in orientations], dtype=np.int64),
        np.array([o.continuous_deg for o in orientations], dtype=np.float64),
    )


def served_notes(persons: Persons, orientations: Sequence[Orientation]) -> dict[str, Any]:
    """What the prose under the table says about the chosen route, measured: where the net was
    left out, the sure and unsure labels' top-1, and what its errors are."""
    predicted, _ = classes_of_orientations(orientations)
    label = persons.label
    distance = class_distance(predicted, label)
    wrong = predicted != label
    # A label whose θ lies within the labels' precision of a class boundary could be either class.
    from_centre = np.abs(circular_difference_deg(persons.theta_deg, class_to_angle(label)))
    near_boundary = CLASS_WIDTH_DEG / 2 - from_centre <= LABEL_PRECISION_DEG
    matrix = confusion_matrix(predicted, label)
    np.fill_diagonal(matrix, 0)
    cells = sorted(((int(matrix[t, p]), t, p) for t in range(NUM_CLASSES) for p in range(NUM_CLASSES) if matrix[t, p]), reverse=True)
    sure = persons.sure
    return {
        "route": SERVED_ROUTE,
        "persons": len(persons),
        "images": len(set(persons.image)),
        "net_max_height_px": NET_MAX_HEIGHT_PX,
        "taller_than_net_max": int(np.sum(persons.box[:, 3] > NET_MAX_HEIGHT_PX)),
        "net_left_out": int(sum("net" not in o.sources for o in orientations)),
        "sure": int(sure.sum()),
        "top1_sure": round(float(np.mean(~wrong[sure])), 3) if sure.any() else None,
        "unsure": int((~sure).sum()),
        "top1_unsure": round(float(np.mean(~wrong[~sure])), 3) if (~sure).any() else None,
        "label_precision_deg": LABEL_PRECISION_DEG,
        "near_boundary": int(near_boundary.sum()),
        "errors": int(wrong.sum()),
        "errors_one_class": int(np.sum(wrong & (distance == 1))),
        "errors_one_class_near_boundary": int(np.sum(wrong & (distance == 1) & near_boundary)),
        "errors_unsure": int(np.sum(wrong & ~sure)),
        "errors_front_back": int(np.sum(distance == NUM_CLASSES // 2)),
        "confusions": [{"label": t, "read_as": p, "persons": n} for n, t, p in cells[:3]],
        "class_persons": [int(n) for n in np.bincount(label, minlength=NUM_CLASSES)],
    }


# --- The routes -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Models:
    """The bundled models, one thread each, as the service loads them."""

    classifier: OrientationClassifier
    detector: MoveNetDetector
    landmarker: BodyLandmarker
    head: OrientationHead | None = None  # the learned head, pooled in where asked for (--landmarks.head)

    @classmethod
    def bundled(cls, head: bool = False) -> Models:
        """The bundled models as served by default; ``head``: with the bundled learned head pooled in."""
        return cls(
            OrientationClassifier.load(BUNDLED_MODEL),
            MoveNetDetector(BUNDLED_MOVENET),
            BodyLandmarker.load(BUNDLED_BLAZEPOSE),
            OrientationHead.load(BUNDLED_HEAD) if head and BUNDLED_HEAD.is_file() else None,
        )


def by_image(persons: Persons) -> dict[str, NDArray[np.int64]]:
    """Each image's persons, in the order the images first come."""
    names = np.array(persons.image)
    return {name: np.flatnonzero(names == name) for name in dict.fromkeys(persons.image)}


def net_probabilities(
    persons: Persons, images: dict[str, NDArray[np.uint8]], classifier: OrientationClassifier
) -> tuple[NDArray[np.float32], float]:
    """The net's probabilities for each person, and its milliseconds per person (cutting the
    crops and classifying them, an image's persons in one batch; median of passes)."""
    where = by_image(persons)

    def one_pass() -> tuple[NDArray[np.float32], float]:
        probabilities = np.zeros((len(persons), NUM_CLASSES), dtype=np.float32)
        started = time.perf_counter()
        for name, index in where.items():
            probabilities[index] = classifier.classify(cut_crops(images[name], persons.box[index], classifier.config))
        return probabilities, (time.perf_counter() - started) * 1000 / max(1, len(persons))

    one_pass()  # warm up
    passes = [one_pass() for _ in range(NET_PASSES)]
    return passes[0][0], float(np.median([ms for _, ms in passes]))


def movenet_keypoints(
    persons: Persons, images: dict[str, NDArray[np.uint8]], detector: MoveNetDetector
) -> tuple[list[NDArray[np.float64]], float]:
    """MoveNet's keypoints on each person's own crop (as ``--detectors.movenet.refine-people`` finds them
    again; all scores 0 where it sees no person there), and its milliseconds per person."""
    none_found = np.zeros((17, 3))  # scores 0: keypoint_theta gives None where the crop has no person
    if len(persons):
        detector.refined_keypoints(images[persons.image[0]], persons.box[0], none_found)  # warm up
    found = []
    started = time.perf_counter()
    for name, box in zip(persons.image, persons.box):
        found.append(detector.refined_keypoints(images[name], box, none_found))
    return found, (time.perf_counter() - started) * 1000 / max(1, len(persons))


def landmark_readings(
    persons: Persons, images: dict[str, NDArray[np.uint8]], landmarker: BodyLandmarker, refine: bool = False, mirror: bool = False
) -> tuple[list[BodyLandmarks], float]:
    """BlazePose's landmarks (and so θ and confidence) for each person's box, one pass or two
    (``refine``; ``mirror``: the mirror test), and the milliseconds per person."""
    if len(persons):
        landmarker.landmarks(images[persons.image[0]], persons.box[0], refine=refine, mirror=mirror)  # warm up
    found = []
    started = time.perf_counter()
    for name, box in zip(persons.image, persons.box):
        found.append(landmarker.landmarks(images[name], box, refine=refine, mirror=mirror))
    return found, (time.perf_counter() - started) * 1000 / max(1, len(persons))


def served_orientations(
    persons: Persons,
    images: dict[str, NDArray[np.uint8]],
    models: Models,
    refine: bool = False,
    keypoints: Sequence[NDArray[np.float64]] | None = None,
    keypoint_kappa: float = 0.0,
    estimate_view: bool = False,
) -> tuple[list[Orientation], float]:
    """Each person's orientation as the service answers it: ``analyse_frame`` on each image with
    its persons' boxes (and their keypoints, where given) and landmarks for every one of them;
    the milliseconds per person of those calls (the net, the landmarks and the fusion)."""
    where = by_image(persons)
    answers: list[Orientation | None] = [None] * len(persons)

    def analyse(name: str, index: NDArray[np.int64]) -> list[Orientation]:
        given = None if keypoints is None else [keypoints[i] for i in index]
        known = KnownBoxes(persons.box[index], keypoints=given)
        landmarks = LandmarkPass(models.landmarker, people=len(index), refine=refine, head=models.head)
        analysis = analyse_frame(
            images[name], models.classifier, models.detector, known, keypoint_kappa, landmarks, estimate_view=estimate_view
        )
        return [person.orientation for person in analysis.persons]

    if where:
        analyse(*next(iter(where.items())))  # warm up
    started = time.perf_counter()
    for name, index in where.items():
        for i, orientation in zip(index, analyse(name, index)):
            answers[i] = orientation
    ms = (time.perf_counter() - started) * 1000 / max(1, len(persons))
    assert all(a is not None for a in answers)
    return [a for a in answers if a is not None], ms


def square_crop(
    image: NDArray[np.uint8], box: NDArray[np.float64], context: float = PEER_CONTEXT, size: int = PEER_SIZE
) -> NDArray[np.uint8]:
    """A square of ``context`` × the box's longer side around its centre, padded past the frame's
    edges by repeating them, at ``size`` × ``size``."""
    x, y, w, h = (float(v) for v in box)
    side = max(1, int(round(context * max(w, h))))
    x0, y0 = int(round(x + w / 2 - side / 2)), int(round(y + h / 2 - side / 2))
    padded = cv2.copyMakeBorder(image, side, side, side, side, cv2.BORDER_REPLICATE)
    crop = padded[y0 + side : y0 + 2 * side, x0 + side : x0 + 2 * side]
    return np.asarray(cv2.resize(crop, (size, size), interpolation=cv2.INTER_AREA), dtype=np.uint8)


def mediapipe_package(python: str) -> Path:
    found = subprocess.run(
        [python, "-c", "import mediapipe, pathlib; print(pathlib.Path(mediapipe.__file__).parent)"],
        check=True,
        capture_output=True,
        text=True,
    )
    return Path(found.stdout.strip())


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def ensure_heavy_model(python: str) -> None:
    """Put MediaPipe Pose's heavy landmark model where mediapipe 0.10.14 looks for it
    (``model_complexity=2``), fetched once with ``npm pack`` into the cache and checked."""
    target = mediapipe_package(python) / "modules" / "pose_landmark" / HEAVY_MODEL
    if target.is_file() and sha256(target) == HEAVY_SHA256:
        return
    cached = cache_dir() / "mediapipe-pose" / HEAVY_MODEL
    if not (cached.is_file() and sha256(cached) == HEAVY_SHA256):
        cached.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cached.parent) as work:
            subprocess.run(["npm", "pack", MEDIAPIPE_POSE_NPM, "--silent"], cwd=work, check=True, timeout=600, stdout=subprocess.DEVNULL)
            (archive,) = Path(work).glob("*.tgz")
            with tarfile.open(archive) as tar:
                member = tar.extractfile(f"package/{HEAVY_MODEL}")
                if member is None:
                    raise FileNotFoundError(f"{HEAVY_MODEL} not in {archive.name}")
                (Path(work) / HEAVY_MODEL).write_bytes(member.read())
            if sha256(Path(work) / HEAVY_MODEL) != HEAVY_SHA256:
                raise ValueError(f"{HEAVY_MODEL} from {MEDIAPIPE_POSE_NPM} is not the expected file (sha256 {HEAVY_SHA256})")
            (Path(work) / HEAVY_MODEL).replace(cached)
    shutil.copyfile(cached, target)


@dataclass(frozen=True)
class PeerAnswers:
    joints: Thetas  # θ by orientation.md's joints rule; None where MediaPipe finds no pose
    shoulders: Thetas  # θ by the shoulder line
    ms_per_person: float
    version: str


def mediapipe_thetas(python: str, persons: Persons, images: dict[str, NDArray[np.uint8]], complexity: int) -> PeerAnswers:
    """MediaPipe Pose's world-landmark θ on square crops by both rules, its milliseconds per
    person, and its version."""
    if complexity == 2:
        ensure_heavy_model(python)
    with tempfile.TemporaryDirectory() as work:
        crops_path, answers_path = Path(work) / "crops.npz", Path(work) / "answers.json"
        np.savez(crops_path, images=np.stack([square_crop(images[name], box) for name, box in zip(persons.image, persons.box)]))
        subprocess.run(
            [python, str(Path(__file__).with_name("mediapipe_peer.py")), str(crops_path), str(answers_path), str(complexity)],
            check=True,
            timeout=3600,
        )
        answers = json.loads(answers_path.read_text())
    return PeerAnswers(
        list(answers["theta_deg"]), list(answers["theta_shoulders_deg"]), float(np.mean(answers["ms"])), str(answers["mediapipe"])
    )


def bench_eyelevel(mediapipe_python: str | None, directory: Path | None = None) -> dict[str, Any]:
    """The table's rows (``eyelevel``) and what the prose says of the chosen route (``eyelevel_notes``)."""
    directory = directory or default_dir()
    persons = load_persons(directory)
    images = load_images(directory, persons.image)
    models = Models.bundled()

    def from_probabilities(p: NDArray[np.floating]) -> Scores:
        return scores(*classes_and_angles(p), persons.label, persons.theta_deg, persons.sure)

    def from_thetas(t: Thetas) -> Scores:
        return scores(*classes_of_thetas(t), persons.label, persons.theta_deg, persons.sure)

    def from_orientations(o: Sequence[Orientation]) -> Scores:
        return scores(*classes_of_orientations(o), persons.label, persons.theta_deg, persons.sure)

    probabilities, net_ms = net_probabilities(persons, images, models.classifier)
    keypoints, movenet_ms = movenet_keypoints(persons, images, models.detector)
    landmarks, landmark_ms = landmark_readings(persons, images, models.landmarker)
    refined, refined_ms = landmark_readings(persons, images, models.landmarker, refine=True)
    served, served_ms = served_orientations(persons, images, models)
    served_refined, served_refined_ms = served_orientations(persons, images, models, refine=True)
    with_keypoints, with_keypoints_ms = served_orientations(persons, images, models, keypoints=keypoints, keypoint_kappa=REFINED_KAPPA)
    rows = [
        row(NET_ROUTE, from_probabilities(probabilities), net_ms),
        row(MOVENET_ROUTE, from_thetas([keypoint_theta(k) for k in keypoints]), movenet_ms),
        row(LANDMARKS_ROUTE, from_thetas([found.theta_deg for found in landmarks]), landmark_ms),
        row(LANDMARKS_REFINED_ROUTE, from_thetas([found.theta_deg for found in refined]), refined_ms),
        row(SERVED_ROUTE, from_orientations(served), served_ms),
        row(SERVED_REFINED_ROUTE, from_orientations(served_refined), served_refined_ms),
        row(WITH_KEYPOINTS_ROUTE, from_orientations(with_keypoints), with_keypoints_ms + movenet_ms),
    ]
    if mediapipe_python:
        for complexity, name in ((1, "full"), (2, "heavy")):
            peer = mediapipe_thetas(mediapipe_python, persons, images, complexity)
            for rule, thetas in (("joints", peer.joints), ("shoulders", peer.shoulders)):
                description = (
                    f"MediaPipe Pose {peer.version} {name} (model_complexity={complexity}; square crops of {PEER_CONTEXT:g} × the box;"
                    f" world landmarks → θ by {PEER_RULES[rule]})"
                )
                rows.append(row(peer_route(name, rule), from_thetas(thetas), peer.ms_per_person, description))
    report: dict[str, Any] = {"eyelevel": rows, "eyelevel_notes": served_notes(persons, served)}
    if BUNDLED_HEAD.is_file():
        headed, headed_ms = served_orientations(persons, images, Models.bundled(head=True))
        rows.insert(
            rows.index(next(r for r in rows if r["route"] == SERVED_ROUTE)) + 1, row(HEAD_ROUTE, from_orientations(headed), headed_ms)
        )
        report["eyelevel_breakdown"] = breakdown(persons, {SERVED_ROUTE: served, HEAD_ROUTE: headed})
    return report


# The people's heights in pixels that the breakdown groups by (the net knows people up to NET_MAX_HEIGHT_PX).
HEIGHT_BINS_PX = (120, 240, 480)


def breakdown(persons: Persons, routes: Mapping[str, Sequence[Orientation]]) -> list[dict[str, Any]]:
    """Top-1 of each route by the label's class, by the person's height and by source: where a
    change helps and where it hurts."""
    right = {name: classes_of_orientations(o)[0] == persons.label for name, o in routes.items()}
    return [
        {"group": name, "persons": int(mask.sum()), **{f"{route} top-1": round(float(r[mask].mean()), 3) for route, r in right.items()}}
        for name, mask in breakdown_groups(persons)
    ]


def breakdown_groups(persons: Persons) -> list[tuple[str, NDArray[np.bool_]]]:
    """The groups the breakdowns read a set by, each with its people: the label's class, the
    person's height (``HEIGHT_BINS_PX``) and the source; empty groups left out."""
    heights = persons.box[:, 3]
    edges = (0, *HEIGHT_BINS_PX, np.inf)
    groups: list[tuple[str, NDArray[np.bool_]]] = [(f"class {k} ({45 * k}°)", persons.label == k) for k in range(NUM_CLASSES)]
    groups += [
        (f"height {lo:g}–{hi - 1:g} px" if np.isfinite(hi) else f"height ≥ {lo:g} px", (heights >= lo) & (heights < hi))
        for lo, hi in zip(edges[:-1], edges[1:])
    ]
    groups += [(f"source {source}", np.array(persons.source) == source) for source in sorted(set(persons.source))]
    return [(name, mask) for name, mask in groups if mask.any()]


def bench_training_set(directory: Path | None = None) -> dict[str, Any]:
    """The landed routes on the eye-level training set, where a learned head is to be fitted and
    chosen (issue 37): the net alone, the landmarks alone and the served route, each with its
    per-class recalls and its worst sources. Nothing is fitted here, so these figures are what
    leave-one-source-out reads of them too: the baseline every head is measured against. The
    learned head is left out: it was trained on these people, so only its own folds may score it."""
    directory = directory or training_dir()
    persons = load_persons(directory)
    images = load_images(directory, persons.image)
    models = Models.bundled()
    probabilities, net_ms = net_probabilities(persons, images, models.classifier)
    landmarks, landmark_ms = landmark_readings(persons, images, models.landmarker)
    served, served_ms = served_orientations(persons, images, models)
    served_classes, served_angles = classes_of_orientations(served)
    rows = [
        row(NET_ROUTE, scores(*classes_and_angles(probabilities), persons.label, persons.theta_deg, persons.sure), net_ms),
        row(
            LANDMARKS_ROUTE,
            scores(*classes_of_thetas([f.theta_deg for f in landmarks]), persons.label, persons.theta_deg, persons.sure),
            landmark_ms,
        ),
        row(SERVED_ROUTE, scores(served_classes, served_angles, persons.label, persons.theta_deg, persons.sure), served_ms),
    ]
    return {
        "eyelevel_train": rows,
        "eyelevel_train_notes": {
            "persons": len(persons),
            "images": len(images),
            "sources": len(set(persons.source)),
            "class_persons": np.bincount(persons.label, minlength=NUM_CLASSES).tolist(),
            "worst_sources": worst_sources(persons, served_classes),
        },
    }


def worst_sources(persons: Persons, predicted: NDArray[np.int64], least: int = 10, shown: int = 5) -> list[dict[str, Any]]:
    """The sources of at least ``least`` persons whose top-1 is lowest, as table rows."""
    names = np.array(persons.source)
    right = predicted == persons.label
    found = [
        {"source": source, "persons": int((names == source).sum()), "top-1": round(float(right[names == source].mean()), 3)}
        for source in dict.fromkeys(persons.source)
        if (names == source).sum() >= least
    ]
    return sorted(found, key=lambda r: (r["top-1"], r["source"]))[:shown]
