"""An eye-level robot's settings as a robot runs them: no boxes given, the server finds the people.

    python -m facing.bench --only robot

Side by side in one run, for the default (CenterNet, 3D landmarks for every person, up to the 32
tallest), the paper's route (``--preset paper``: HOG, the net alone), MoveNet as
an earlier README's robot line ran it (256 px, score 0.2, refined keypoints for 2 at κ = 6), an
earlier preset (MoveNet at 384 px) and CenterNet with a fixed count of people read:
- people found on the eye-level dev set: a labelled person counts as found where one detection
  overlaps their box at IoU ≥ 0.3 (one-to-one); the dev set's boxes are not exhaustive, so
  precision comes from PETS09-S2L1, whose ground truth is (every 8th frame, IoU ≥ 0.5);
- the orientation of the people found, through the served path (``Perceiver.perceive``);
- the default on a real server: ``POST /v1/frames`` with the dev set's three-person
  images at 640×480 (p50 over 30 requests), and a stream of them at 7 fps (p95 age).
On the PETS val persons (3, 11, 19) the same servers' orientation without boxes: a val person is
found where a detection overlaps their labelled box at IoU ≥ 0.5, and read as eye level (no camera
model) and with PETS's own camera model given, as a user who knows it would give it.
The dev set is measured, never fitted: nothing here chooses a parameter.
"""

from __future__ import annotations

import json
import math
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import cv2
import httpx
import numpy as np
from numpy.typing import NDArray

from facing.bench.box_calibration import detection_f1
from facing.bench.eyelevel import Persons, default_dir, load_images, load_persons, scores
from facing.bench.serving import bench_stream, percentile, post_frame, start_server
from facing.core.boxes import match_boxes
from facing.core.classifier import OrientationClassifier
from facing.core.geometry import CameraModel
from facing.core.view import ViewEvidence
from facing.model import pets
from facing.service.config.settings import Settings
from facing.service.frames.networks import detector_for
from facing.service.frames.perceiver import Perceiver, Perception, Surroundings
from facing.service.perception.landmarks import BodyLandmarker

EYELEVEL_IOU = 0.3
PETS_FRAME_STEP = 8
ROBOT_SIZE = (640, 480)
REST_REQUESTS = 30
STREAM_FPS, STREAM_SECONDS = 7.0, 20.0
# The servers whose latency is measured, side by side, by id: the default (what `scripts/serve`
# runs), and MoveNet in CenterNet's place; each with its flags.
SERVERS: dict[str, list[str]] = {
    "default": [],
    "movenet-384": ["--detectors.default", "movenet", "--detectors.movenet.size", "384", "--detectors.movenet.score-threshold", "0.1"],
}
PREVIOUS_PRESET = {"detectors": {"default": "movenet", "movenet": {"size": 384, "score_threshold": 0.1}}, "landmarks": {"people": 3}}
DEFAULT_ROW = "default"
# The settings compared without boxes, by id: each with its description and its changes to the defaults.
CONFIGS: dict[str, tuple[str, dict[str, Any]]] = {
    "paper": ("--preset paper (HOG, the net alone)", {"preset": "paper"}),
    "movenet-refined": (
        "MoveNet 256 px, score 0.2, refined keypoints for 2 at κ 6 (an earlier robot line)",
        {"detectors": {"default": "movenet", "movenet": {"refine_people": 2}}, "landmarks": {"keypoint_kappa": 6.0, "people": 0}},
    ),
    "movenet-384": ("MoveNet 384 px, score 0.1, landmarks for the 3 tallest (an earlier preset)", PREVIOUS_PRESET),
    "centernet-3": ("CenterNet, landmarks for the 3 tallest", {"landmarks": {"people": 3}}),
    "centernet-6": ("CenterNet, landmarks for the 6 tallest (the robot preset until 2026-12-21)", {"landmarks": {"people": 6}}),
    DEFAULT_ROW: ("the default (CenterNet, landmarks for every person, up to 32)", {}),
}
PRESET_ROW = DEFAULT_ROW
PETS_IOU = 0.5
# The PETS val rows: the paper's route, the robot preset when issue 24 was filed, the default.
PETS_VAL_ROWS = ("paper", "centernet-6", DEFAULT_ROW)


def pets_camera(path: Path | None = None) -> CameraModel:
    """PETS09-S2L1's camera as a ``CameraModel``, from its Tsai calibration: focal lengths in
    pixels (the scale factor sx on x), the centre's height and the optical axis's tilt below the
    horizon (the small roll is left out)."""
    path = path or pets.default_data_dir() / "calibration_View_001.xml"
    root = ET.parse(path).getroot()
    geometry, intrinsic, extrinsic = (root.find(tag) for tag in ("Geometry", "Intrinsic", "Extrinsic"))
    if geometry is None or intrinsic is None or extrinsic is None:
        raise ValueError(f"{path}: not a Tsai calibration (Geometry, Intrinsic, Extrinsic)")
    g, i, e = ({k: float(v) for k, v in element.attrib.items()} for element in (geometry, intrinsic, extrinsic))
    axis = pets.rotation_zyx(e["rx"], e["ry"], e["rz"]).T @ np.array([0.0, 0.0, 1.0])  # the optical axis in the world
    return CameraModel(
        fx=i["focal"] * i["sx"] / g["dpx"],
        fy=i["focal"] / g["dpy"],
        cx=i["cx"],
        cy=i["cy"],
        height_m=float(pets.load_camera_centre(path)[2]),
        pitch_rad=float(np.arcsin(-axis[2])),
    )


def perceiver_for(config: dict[str, Any]) -> Perceiver:
    """The perception path that ``config`` (changes to the default settings) makes, its models loaded."""
    settings = Settings(**config)
    return Perceiver.configured(
        settings.landmarks,
        settings.planner.robot_radius_m,
        OrientationClassifier.load(settings.server.model_path, settings.server.onnx()),
        detector_for(settings),
        BodyLandmarker.load(settings.landmarks.model_path, settings.server.onnx()) if settings.landmarks.people > 0 else None,
    )


def pets_val_perceived(
    name: str,
    labels: pets.Labels,
    frames: dict[int, NDArray[np.uint8]],
    setup: tuple[str, dict[str, Any]] | None = None,
    perceiver: Perceiver | None = None,
    view_frames: int = 1,
) -> tuple[dict[str, Any], dict[int, Perception]]:
    """One setting's orientation of the PETS val persons it finds, as eye level and with the camera
    given: the setting ``name`` of ``CONFIGS``, or ``setup`` (its description and its changes) under
    that name; ``perceiver``: that setting's path, already loaded. With the row, what the setting
    perceived in each labelled frame with no camera model (for what else a bench reads from it, such as the view). With ``view_frames`` above 1 the
    frames are a stream whose last ``view_frames`` frames' detections say the view (V3)."""
    description, config = setup or CONFIGS[name]
    perceiver = perceiver or perceiver_for(config)
    row: dict[str, Any] = {"settings": name, "description": description}
    eye_level: dict[int, Perception] = {}
    evidence = ViewEvidence(view_frames - 1) if view_frames > 1 else None
    for view, surroundings in (("eye_level", Surroundings(view_evidence=evidence)), ("camera_given", Surroundings(camera=pets_camera()))):
        predicted = np.full(len(labels), -1, dtype=np.int64)
        for number in np.unique(labels.frame):
            index = np.flatnonzero(labels.frame == number)
            perception = perceiver.perceive(frames[int(number)], surroundings)  # its detections join the evidence
            if view == "eye_level":
                eye_level[int(number)] = perception
            seen = perception.persons
            boxes = np.array([p.person.box for p in seen], dtype=np.float64).reshape(-1, 4)
            for d, t in match_boxes(boxes, labels.box[index].astype(np.float64), PETS_IOU):
                predicted[index[t]] = seen[d].person.orientation.class_
        found = predicted >= 0
        row["found"] = f"{int(found.sum())} of {len(labels)}"
        row[f"top1_of_found_{view}"] = round(float(np.mean(predicted[found] == labels.label[found])), 3) if found.any() else None
        row[f"top1_of_all_{view}"] = round(float(np.mean(predicted == labels.label)), 3)
    return row, eye_level


def found_people(detected: list[NDArray[np.float64]], persons: Persons, names: list[str]) -> list[tuple[int, int]]:
    """(detection index in its image's list, person index) for every labelled person found."""
    pairs = []
    for name, boxes in zip(names, detected):
        labelled = [i for i, image in enumerate(persons.image) if image == name]
        for d, t in match_boxes(boxes, persons.box[labelled], EYELEVEL_IOU):
            pairs.append((d, labelled[t]))
    return pairs


def config_row(
    name: str,
    persons: Persons,
    images: dict[str, NDArray[np.uint8]],
    pets_frames: dict[int, NDArray[np.uint8]],
    pets_truth: list[NDArray[np.float64]],
    setup: tuple[str, dict[str, Any]] | None = None,
    perceiver: Perceiver | None = None,
) -> dict[str, Any]:
    """One setting's people found and their orientation on the dev set, and its PETS detection: the
    setting ``name`` of ``CONFIGS``, or ``setup`` (its description and its changes) under that name; ``perceiver``: that setting's path, already loaded."""
    description, config = setup or CONFIGS[name]
    perceiver = perceiver or perceiver_for(config)
    detector = perceiver.detector
    names = list(dict.fromkeys(persons.image))
    perceiver.perceive(images[names[0]])  # warm up
    detected, orientations, times = [], {}, []
    for image_name in names:
        started = time.perf_counter()
        perception = perceiver.perceive(images[image_name])
        times.append((time.perf_counter() - started) * 1000)
        detected.append(np.array([seen.person.box for seen in perception.persons], dtype=np.float64).reshape(-1, 4))
        orientations[image_name] = [seen.person.orientation for seen in perception.persons]
    pairs = found_people(detected, persons, names)
    predicted = np.full(len(persons), -1, dtype=np.int64)
    angle = np.full(len(persons), np.nan)
    for d, t in pairs:
        o = orientations[persons.image[t]][d]
        predicted[t], angle[t] = o.class_, o.continuous_deg
    over_all = scores(predicted, angle, persons.label, persons.theta_deg, persons.sure)
    found = predicted >= 0
    over_found = scores(predicted[found], angle[found], persons.label[found], persons.theta_deg[found], persons.sure[found])
    pets_started = time.perf_counter()
    pets_found = [detector.detect(pets_frames[f]).boxes for f in sorted(pets_frames)]
    pets_ms = (time.perf_counter() - pets_started) * 1000 / len(pets_frames)
    pets_scores = detection_f1(pets_found, pets_truth)
    return {
        "settings": name,
        "description": description,
        "dev_found": f"{int(found.sum())} of {len(persons)}",
        "dev_recall": round(float(found.mean()), 3),
        "top1_of_found": round(over_found.top1, 3),
        "within_one_of_found": round(over_found.within_one_class, 3),
        "mae_deg_of_found": round(over_found.mae_deg, 1),
        "top1_of_all": round(over_all.top1, 3),
        "dev_ms_per_image_p50": round(float(np.median(times)), 1),
        "pets_precision": pets_scores["precision"],
        "pets_recall": pets_scores["recall"],
        "pets_f1": pets_scores["f1"],
        "pets_ms_per_frame": round(pets_ms, 1),
    }


def letterboxed(image: NDArray[np.uint8], size: tuple[int, int] = ROBOT_SIZE) -> bytes:
    """``image`` scaled to fit ``size`` (w, h), padded black, as a robot's camera JPEG."""
    width, height = size
    scale = min(width / image.shape[1], height / image.shape[0])
    resized = cv2.resize(image, (round(image.shape[1] * scale), round(image.shape[0] * scale)), interpolation=cv2.INTER_AREA)
    canvas = np.zeros((height, width, 3), dtype=np.uint8)
    y0, x0 = (height - resized.shape[0]) // 2, (width - resized.shape[1]) // 2
    canvas[y0 : y0 + resized.shape[0], x0 : x0 + resized.shape[1]] = resized
    return bytes(cv2.imencode(".jpg", cv2.cvtColor(canvas, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes())


def three_person_jpegs(persons: Persons, images: dict[str, NDArray[np.uint8]]) -> list[bytes]:
    """The eye-level dev set's images of three people, letterboxed to a robot's 640 × 480 JPEG:
    what the robot route's speed is measured on (issue 27's target)."""
    return [letterboxed(images[name]) for name in dict.fromkeys(persons.image) if persons.image.count(name) == 3]


def robot_route_jpegs(directory: Path | None = None) -> list[bytes]:
    """``three_person_jpegs`` of the dev set, loaded here."""
    persons = load_persons(directory or default_dir())
    return three_person_jpegs(persons, load_images(directory or default_dir(), persons.image))


def latency_rows(server: str, url: str, jpegs: list[bytes]) -> list[dict[str, Any]]:
    times = []
    persons = []
    with httpx.Client(base_url=url, timeout=60) as client:
        post_frame(client, jpegs[0])  # warm up
        for i in range(REST_REQUESTS):
            ms, found = post_frame(client, jpegs[i % len(jpegs)])
            times.append(ms)
            persons.append(found)
    stream = bench_stream(url, jpegs, STREAM_FPS, STREAM_SECONDS, ROBOT_SIZE)
    return [
        {
            "server": server,
            "what": f"POST /v1/frames, {ROBOT_SIZE[0]}×{ROBOT_SIZE[1]}",
            "persons_per_frame": round(float(np.mean(persons)), 2),
            "p50_ms": round(percentile(times, 50), 1),
            "p95_ms": round(percentile(times, 95), 1),
        },
        {
            "server": server,
            "what": f"stream at {STREAM_FPS:g} fps, {ROBOT_SIZE[0]}×{ROBOT_SIZE[1]}",
            "answered": f"{stream['answered']} of {stream['frames_sent']}",
            "age_p50_ms": stream["age_p50_ms"],
            "age_p95_ms": stream["age_p95_ms"],
        },
    ]


# The dev set's persons and images, PETS frames and their ground-truth boxes (route_inputs).
RouteInputs = tuple[Persons, dict[str, NDArray[np.uint8]], dict[int, NDArray[np.uint8]], list[NDArray[np.float64]]]


def route_inputs(directory: Path | None = None) -> RouteInputs:
    """What ``config_row`` measures on: the dev set's persons and images, and every
    ``PETS_FRAME_STEP``-th PETS frame with its ground-truth boxes."""
    persons = load_persons(directory or default_dir())
    images = load_images(directory or default_dir(), persons.image)
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    pets_numbers = sorted({int(f) for f in gt.frame})[::PETS_FRAME_STEP]
    pets_frames = pets.read_frames(pets.default_video_path(), set(pets_numbers))
    return persons, images, pets_frames, [gt.box[gt.frame == f] for f in pets_numbers]


def pets_val_inputs() -> tuple[pets.Labels, dict[int, NDArray[np.uint8]]]:
    """What ``pets_val_perceived`` measures on: the PETS val persons' labels and their frames."""
    val = pets.split_labels(pets.load_labels(), "val")
    return val, pets.read_frames(pets.default_video_path(), {int(f) for f in val.frame})


def accuracy_row(
    name: str,
    setup: tuple[str, dict[str, Any]],
    perceiver: Perceiver,
    route: RouteInputs,
    val: tuple[pets.Labels, dict[int, NDArray[np.uint8]]],
) -> dict[str, Any]:
    """``config_row`` with ``pets_val_perceived``'s top-1 of the persons found beside it (``pets_val_…``):
    one setting's every gated accuracy figure, from one loaded path."""
    row = config_row(name, *route, setup, perceiver)
    val_row, _ = pets_val_perceived(name, *val, setup, perceiver)
    return row | {f"pets_val_{key}": value for key, value in val_row.items() if key.startswith("top1_of_found")}


def bench_robot(directory: Path | None = None) -> dict[str, Any]:
    persons, images, pets_frames, pets_truth = route_inputs(directory)
    rows = []
    for name in CONFIGS:
        rows.append(config_row(name, persons, images, pets_frames, pets_truth))
        print(json.dumps(rows[-1]))
    val, val_frames = pets_val_inputs()
    pets_val = []
    for name in PETS_VAL_ROWS:
        pets_val.append(pets_val_perceived(name, val, val_frames)[0])
        print(json.dumps(pets_val[-1]))
    del val_frames
    jpegs = three_person_jpegs(persons, images)
    latency = []
    for server, args in SERVERS.items():
        process, url = start_server(args)
        try:
            latency += latency_rows(server, url, jpegs)
        finally:
            process.terminate()
            process.wait(timeout=30)
    for line in latency:
        print(json.dumps(line))
    camera = pets_camera()
    pets_view = {"boxes": len(val), "height_m": round(camera.height_m, 2), "pitch_deg": round(math.degrees(camera.pitch_rad), 1)}
    return {"detection": rows, "pets_val": pets_val, "pets_view": pets_view, "latency": latency, "three_person_images": len(jpegs)}
