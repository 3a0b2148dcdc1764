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
from facing.bench.robot import perceiver_for, pets_camera, pets_val_inputs, pets_val_perceived
from facing.core.geometry import CameraModel
from facing.core.view import WINDOW_FRAMES, ViewEvidence
from facing.model import pets
from facing.service.frames.perceiver import Perceiver
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, analyse_frame
from facing.service.perception.view import View

TRAIN_EVERY = 8  # PETS train: every 8th labelled frame, as the rule was declared; val: every frame, as the PETS val tables
COST_POINTS = 0.005  # the eye-level training set may lose at most half a point


PetsInputs = tuple[pets.Labels, dict[int, NDArray[np.uint8]]]  # a split's labels and its labelled frames


def pets_labelled(
    inputs: PetsInputs, models: Models, estimate: bool, camera: CameraModel | None = None, view_frames: int = 1
) -> tuple[dict[str, Any], list[View]]:
    """The route on the labelled boxes of a PETS split's persons (no camera model, or ``camera``
    given), the frames in order as a stream whose last ``view_frames`` frames say the view (V3; 1:
    each frame alone, V2); and each frame's view."""
    labels, frames = inputs
    evidence = ViewEvidence(view_frames - 1) if view_frames > 1 else None
    predicted, truth, views = [], [], []
    for number in sorted(frames):
        index = np.flatnonzero(labels.frame == number)
        boxes = labels.box[index].astype(np.float64)
        landmarks = LandmarkPass(models.landmarker, people=len(boxes))
        image = frames[number]
        analysis = analyse_frame(
            image,
            models.classifier,
            models.detector,
            KnownBoxes(boxes),
            0.0,
            landmarks,
            camera,
            estimate_view=estimate,
            earlier_view=evidence,
        )
        if evidence is not None:  # labelled boxes carry no detector's score: they join as the stream's detections would
            evidence.add(boxes, (image.shape[1], image.shape[0]))
        predicted += [p.orientation.class_ for p in analysis.persons]
        truth += labels.label[index].tolist()
        views.append(analysis.view)
    return scored(np.array(predicted), np.array(truth)), views


def pets_train_inputs(every: int = TRAIN_EVERY) -> PetsInputs:
    """The PETS train persons' labels, and every ``every``-th of their labelled frames."""
    labels = pets.split_labels(pets.load_labels(), "train")
    wanted = sorted(set(int(f) for f in labels.frame))[::every]
    return labels, pets.read_frames(pets.default_video_path(), set(wanted))


def every_nth(inputs: PetsInputs, every: int) -> PetsInputs:
    """The same labels with every ``every``-th of the frames, without reading the video again."""
    labels, frames = inputs
    return labels, {n: frames[n] for n in sorted(frames)[::every]}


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


def chosen_for_streams(rows: dict[str, dict[str, Any]]) -> str:
    """V3's declared rule over PETS train streamed (``rows[variant]``: its top-1 and its estimates'
    median height error): V3 if it raises the top-1 over V2 and its heights are no worse."""
    v2, v3 = rows["V2"], rows["V3"]
    gains = v3["top-1"] > v2["top-1"]
    error_v2, error_v3 = v2.get("median height error (m)"), v3.get("median height error (m)")
    no_worse = error_v3 is not None and (error_v2 is None or error_v3 <= error_v2)
    return "V3" if gains and no_worse else "V2"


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
    train_all = pets_train_inputs(every=1)  # read once: V3's stream takes every labelled frame, the rule's V2 every 8th
    train_inputs = every_nth(train_all, TRAIN_EVERY)
    for variant, estimate in (("V0", False), ("V2", True)):
        pets_row, train_views[variant] = pets_labelled(train_inputs, models, estimate)
        training[variant] = {"pets train": pets_row, "eye-level train": eyelevel_scored(False, models, estimate)}
    choice = chosen(training)
    estimate = choice == "V2"
    # Measured once, after the choice: the dev set, and PETS val with boxes and without.
    val_inputs = pets_val_inputs()
    val, val_views = pets_labelled(val_inputs, models, estimate)
    val_camera, _ = pets_labelled(val_inputs, models, False, camera)
    dev = eyelevel_scored(True, models, estimate)
    perceiver = perceiver_for({"landmarks": {"view_from_people": estimate}})
    found, perceived = pets_val_perceived("default", *val_inputs, ("the default, as chosen", {}), perceiver)
    found_views = [perceived[n].view for n in sorted(perceived)]
    streams = bench_streams(models, camera, train_all, val_inputs, perceiver)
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
        **streams,
        "view_notes": {
            "chosen": choice,
            "chosen_for_streams": streams["view_stream_notes"]["chosen"],
            "pets_camera_height_m": round(camera.height_m, 2),
            "pets_camera_pitch_deg": round(float(np.degrees(camera.pitch_rad)), 1),
            "seconds": round(time.perf_counter() - started, 1),
        },
    }


def bench_streams(models: Models, camera: CameraModel, train: PetsInputs, val_inputs: PetsInputs, perceiver: Perceiver) -> dict[str, Any]:
    """V3 against V2 on PETS train as a stream (labelled boxes, every labelled frame in order), by
    the declared rule; then, where V3 is chosen, the PETS val persons streamed the same way, on their
    labelled boxes and found by the detector, once."""
    rows: dict[str, dict[str, Any]] = {}
    for variant, frames in (("V2", 1), ("V3", WINDOW_FRAMES)):
        row, views = pets_labelled(train, models, True, view_frames=frames)
        rows[variant] = {**row, **views_summary(views, camera)}
    choice = chosen_for_streams(rows)
    # Not in the rule, which was declared on labelled boxes: the same training stream as the
    # detector finds it, what a stream has (checked after the val persons were measured once).
    found_rows = []
    for variant, frames in (("V2", 1), ("V3", WINDOW_FRAMES)):
        found, perceived = pets_val_perceived("default", *train, (variant, {}), perceiver, view_frames=frames)
        found_rows.append(
            {
                "variant": variant,
                "set": "PETS train streamed, found by the detector",
                "persons": found["found"],
                "top-1": found["top1_of_all_eye_level"],
                **views_summary([perceived[n].view for n in sorted(perceived)], camera),
            }
        )
    measured: list[dict[str, Any]] = []
    if choice == "V3":
        labelled, labelled_views = pets_labelled(val_inputs, models, True, view_frames=WINDOW_FRAMES)
        found, perceived = pets_val_perceived("default", *val_inputs, ("V3", {}), perceiver, view_frames=WINDOW_FRAMES)
        found_views = [perceived[n].view for n in sorted(perceived)]
        measured = [
            {"set": "PETS val streamed, labelled boxes, no camera model", **labelled, **views_summary(labelled_views, camera)},
            {
                "set": "PETS val streamed, found by the detector, no camera model",
                "persons": found["found"],
                "top-1": found["top1_of_all_eye_level"],
                **views_summary(found_views, camera),
            },
        ]
    return {
        "view_streams": [{"variant": variant, "set": "PETS train streamed, labelled boxes", **row} for variant, row in rows.items()],
        "view_streams_found": found_rows,
        "view_streams_measured": measured,
        "view_stream_notes": {"chosen": choice, "window_frames": WINDOW_FRAMES, "train_frames": len(train[1])},
    }
