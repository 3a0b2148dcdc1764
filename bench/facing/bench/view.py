"""Issue 38's view found, not told: V0 (eye level assumed) against V2 (the camera's height from the
frame's people, ``core.view``), chosen on the training sets, then measured once.

    python -m facing.bench --only view        # a few minutes

The rule (``docs/variants.md``): V2 is served if, with no camera model, it raises the PETS train
persons' top-1 on their labelled boxes and costs the eye-level training set no more than half a
point. The dev set and the PETS val persons (labelled boxes, and found by the detector) are measured
after the choice, with the estimate's camera height against PETS's calibration.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.bench.eyelevel import Models, default_dir, load_images, load_persons, served_orientations, training_dir
from facing.bench.robot import perceiver_for, pets_camera, pets_val_inputs, pets_val_row
from facing.core.geometry import CameraModel
from facing.model import pets
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, analyse_frame
from facing.service.perception.view import View

TRAIN_EVERY = 8  # PETS train: every 8th labelled frame, as the rule was declared; val: every frame, as the PETS val tables
COST_POINTS = 0.005  # the eye-level training set may lose at most half a point


def pets_labelled(
    split: pets.Split, models: Models, estimate: bool, camera: CameraModel | None = None
) -> tuple[dict[str, Any], list[View]]:
    """The route on the labelled boxes of a PETS split's persons (no camera model, or ``camera``
    given); and each frame's view."""
    labels, frames = pets_val_inputs() if split == "val" else pets_train_inputs()
    wanted = sorted(frames)
    predicted, truth, views = [], [], []
    for number in wanted:
        index = np.flatnonzero(labels.frame == number)
        boxes = labels.box[index].astype(np.float64)
        landmarks = LandmarkPass(models.landmarker, people=len(boxes))
        analysis = analyse_frame(
            frames[number], models.classifier, models.detector, KnownBoxes(boxes), 0.0, landmarks, camera, estimate_view=estimate
        )
        predicted += [p.orientation.class_ for p in analysis.persons]
        truth += labels.label[index].tolist()
        views.append(analysis.view)
    return scored(np.array(predicted), np.array(truth)), views


def pets_train_inputs() -> tuple[pets.Labels, dict[int, NDArray[np.uint8]]]:
    labels = pets.split_labels(pets.load_labels(), "train")
    wanted = sorted(set(int(f) for f in labels.frame))[::TRAIN_EVERY]
    return labels, pets.read_frames(pets.default_video_path(), set(wanted))


def scored(predicted: NDArray[np.int64], truth: NDArray[np.int64]) -> dict[str, Any]:
    distance = np.minimum((predicted - truth) % 8, (truth - predicted) % 8)
    return {
        "persons": len(truth),
        "top-1": round(float(np.mean(predicted == truth)), 3),
        "within one": round(float(np.mean(distance <= 1)), 3),
    }


def eyelevel_scored(directory_is_dev: bool, models: Models, estimate: bool) -> dict[str, Any]:
    directory = default_dir() if directory_is_dev else training_dir()
    persons = load_persons(directory)
    orientations, _ = served_orientations(persons, load_images(directory, persons.image), models, estimate_view=estimate)
    return scored(np.array([o.class_ for o in orientations]), np.asarray(persons.label))


def views_summary(views: Sequence[View], truth: CameraModel | None = None) -> dict[str, Any]:
    """How often a frame's view was estimated, how often as seen from above, and the heights'
    median; against a ``truth`` camera model, the median errors of the height and of the pitch the
    horizon gives with that camera's focal length and centre."""
    estimated = [v for v in views if v.source == "estimated" and v.camera_height_m is not None]
    heights = np.array([v.camera_height_m for v in estimated], dtype=np.float64)
    out: dict[str, Any] = {
        "frames": len(views),
        "estimated": len(estimated),
        "elevated": sum(v.elevated for v in views),
        "median height (m)": round(float(np.median(heights)), 2) if len(heights) else None,
    }
    if truth is not None and len(heights):
        horizons = np.array([v.horizon_y for v in estimated if v.horizon_y is not None], dtype=np.float64)
        pitch = np.degrees(np.arctan2(truth.cy - horizons, truth.fy))  # the optical axis this far below the horizon
        out["median height error (m)"] = round(float(np.median(np.abs(heights - truth.height_m))), 2)
        out["median pitch (°)"] = round(float(np.median(pitch)), 1)
        out["median pitch error (°)"] = round(float(np.median(np.abs(pitch - np.degrees(truth.pitch_rad)))), 1)
    return out


def chosen(rows: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The declared rule over the training sets' rows (``rows[variant][set]``)."""
    v0, v2 = rows["V0"], rows["V2"]
    gains = v2["pets train"]["top-1"] > v0["pets train"]["top-1"]
    costs = v0["eye-level train"]["top-1"] - v2["eye-level train"]["top-1"]
    return "V2" if gains and costs <= COST_POINTS else "V0"


def bench_view() -> dict[str, Any]:
    started = time.perf_counter()
    models = Models.bundled()
    camera = pets_camera()
    training: dict[str, dict[str, dict[str, Any]]] = {}
    train_views: dict[str, list[View]] = {}
    for variant, estimate in (("V0", False), ("V2", True)):
        pets_row, train_views[variant] = pets_labelled("train", models, estimate)
        training[variant] = {"pets train": pets_row, "eye-level train": eyelevel_scored(False, models, estimate)}
    choice = chosen(training)
    estimate = choice == "V2"
    # Measured once, after the choice: the dev set, and PETS val with boxes and without.
    val, val_views = pets_labelled("val", models, estimate)
    val_camera, _ = pets_labelled("val", models, False, camera)
    dev = eyelevel_scored(True, models, estimate)
    perceiver = perceiver_for({"landmarks": {"view_from_people": estimate}})
    labels, frames = pets_val_inputs()
    found = pets_val_row("default", labels, frames, ("the default, as chosen", {}), perceiver)
    found_views = [perceiver.perceive(frames[n]).view for n in sorted(frames)]
    rows = [{"variant": variant, "set": name, **row} for variant, sets in training.items() for name, row in sets.items()]
    return {
        "view": rows,
        "view_measured": [
            {"set": "dev set (labelled boxes)", **dev},
            {"set": "PETS val, labelled boxes, no camera model", **val},
            {"set": "PETS val, labelled boxes, camera model given", **val_camera},
            {
                "set": "PETS val, found by the detector, no camera model",
                "persons": found["found"],
                "top-1": found["top1_of_all_eye_level"],
                "within one": None,
            },
            {
                "set": "PETS val, found by the detector, camera model given",
                "persons": found["found"],
                "top-1": found["top1_of_all_camera_given"],
                "within one": None,
            },
        ],
        "view_estimates": [
            {"boxes": "PETS train, labelled", **views_summary(train_views["V2"], camera)},
            {"boxes": "PETS val, labelled", **views_summary(val_views, camera)},
            {"boxes": "PETS val, the detector's", **views_summary(found_views, camera)},
        ],
        "view_notes": {
            "chosen": choice,
            "pets_camera_height_m": round(camera.height_m, 2),
            "pets_camera_pitch_deg": round(float(np.degrees(camera.pitch_rad)), 1),
            "seconds": round(time.perf_counter() - started, 1),
        },
    }
