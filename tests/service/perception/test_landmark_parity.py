"""The bundled BlazePose ONNX against the original: ``pose_landmark_full.tflite`` in the TFLite
runtime that MediaPipe itself runs, in a venv of its own (``scripts/landmark-reference-venv``;
the service never imports TFLite). Both see the same input tensors, cut by the service from real
people: PETS09-S2L1 train persons of every size, and the people in opencv-doc's photographs.
``pytest -s`` prints the largest differences (service/facing/service/models/BLAZEPOSE.md quotes them)."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from facing.core.orientation import circular_difference_deg
from facing.model import pets
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE
from facing.service.perception.landmarks import (
    LANDMARKS_OUTPUT,
    PRESENCE_OUTPUT,
    WORLD_OUTPUT,
    BodyLandmarker,
    Region,
    region_from_box,
    torso_theta,
)

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[3]
REFERENCE_VENV = REPO / ".venv-landmark-reference"
REFERENCE_PYTHON = REFERENCE_VENV / "bin" / "python"
REFERENCE_MODEL = REFERENCE_VENV / "pose_landmark_full.tflite"  # written last by the script: the venv is complete
OPENCV_DATA = Path("/usr/share/doc/opencv-doc/examples/data")
# (file, person box x, y, w, h, region rotation): the people in opencv-doc's photographs.
PHOTO_PEOPLE = (
    ("messi5.jpg", (65, 60, 395, 275), 0.0),  # a footballer mid-kick, in colour
    ("messi5.jpg", (65, 60, 395, 275), 0.3),  # the same in a turned region, as a refined pass cuts one
    ("basketball1.png", (30, 80, 135, 400), 0.0),  # grey: two people playing catch, one cut by the frame
    ("basketball1.png", (435, 20, 205, 460), 0.0),
)
PETS_PEOPLE = 12

# What matters downstream: a pixel of the 256 × 256 input, a centimetre, a thousandth of
# probability, a degree of θ. The two runtimes agree a thousand times more closely than this.
TOLERANCE = {"image_px": 1.0, "depth_px": 1.0, "world_m": 0.01, "presence": 1e-3, "visibility": 1e-3, "theta_deg": 1.0}


@dataclass(frozen=True)
class Outputs:
    landmarks: NDArray[np.float64]  # N × 39 × 5: x, y, z in input pixels; visibility and presence logits
    presence: NDArray[np.float64]  # N, the person's probability
    world: NDArray[np.float64]  # N × 39 × 3 metres

    @classmethod
    def of(cls, landmarks: NDArray[np.floating], presence: NDArray[np.floating], world: NDArray[np.floating]) -> Outputs:
        n = len(landmarks)
        return cls(
            np.asarray(landmarks, dtype=np.float64).reshape(n, 39, 5),
            np.asarray(presence, dtype=np.float64).reshape(n),
            np.asarray(world, dtype=np.float64).reshape(n, 39, 3),
        )


def largest_differences(ours: Outputs, reference: Outputs) -> dict[str, float]:
    """The largest difference over all crops and landmarks, per quantity."""

    def probability(logits: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(1.0 / (1.0 + np.exp(-logits)), dtype=np.float64)

    thetas = []
    for a, b in zip(ours.world, reference.world, strict=True):
        theta_a, theta_b = torso_theta(a[:33]), torso_theta(b[:33])
        thetas.append(np.inf if theta_a is None or theta_b is None else abs(float(circular_difference_deg(theta_a, theta_b))))
    return {
        "image_px": float(np.abs(ours.landmarks[..., :2] - reference.landmarks[..., :2]).max()),
        "depth_px": float(np.abs(ours.landmarks[..., 2] - reference.landmarks[..., 2]).max()),
        "world_m": float(np.abs(ours.world - reference.world).max()),
        "presence": float(np.abs(ours.presence - reference.presence).max()),
        "visibility": float(np.abs(probability(ours.landmarks[:, :33, 3:]) - probability(reference.landmarks[:, :33, 3:])).max()),
        "theta_deg": max(thetas),
    }


@pytest.fixture(scope="module")
def inputs(pets_dir: Path, video_path: Path) -> NDArray[np.float32]:
    """N × 256 × 256 × 3 input tensors, cut by the service from real people."""
    labels = pets.split_labels(pets.load_labels(pets_dir), "train")
    by_height = np.argsort(labels.box[:, 3], kind="stable")
    chosen = by_height[np.linspace(0, len(by_height) - 1, PETS_PEOPLE).round().astype(int)]  # smallest to largest
    frames = pets.read_frames(video_path, {int(labels.frame[i]) for i in chosen})
    tensors = [BodyLandmarker.input_tensor(frames[int(labels.frame[i])], region_from_box(labels.box[i]))[0] for i in chosen]
    for name, box, rotation in PHOTO_PEOPLE:
        if (OPENCV_DATA / name).is_file():
            bgr = cv2.imread(str(OPENCV_DATA / name))
            assert bgr is not None, name
            image = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
            upright = region_from_box(box)
            region = Region(upright.centre_x, upright.centre_y, upright.side, rotation)
            tensors.append(BodyLandmarker.input_tensor(image, region)[0])
    return np.stack(tensors)


@pytest.fixture(scope="module")
def reference(inputs: NDArray[np.float32], tmp_path_factory: pytest.TempPathFactory) -> Outputs:
    if not (REFERENCE_PYTHON.is_file() and REFERENCE_MODEL.is_file()):
        subprocess.run(["bash", str(REPO / "scripts" / "landmark-reference-venv")], cwd=REPO, check=True, timeout=1200)
    work = tmp_path_factory.mktemp("landmark-reference")
    np.savez(work / "inputs.npz", inputs=inputs)
    script = REPO / "scripts" / "landmark_reference.py"
    subprocess.run([str(REFERENCE_PYTHON), str(script), str(work / "inputs.npz"), str(work / "outputs.npz")], check=True, timeout=600)
    found = np.load(work / "outputs.npz")
    return Outputs.of(found[LANDMARKS_OUTPUT], found[PRESENCE_OUTPUT], found[WORLD_OUTPUT])


@pytest.fixture(scope="module")
def landmarker() -> BodyLandmarker:
    return BodyLandmarker.load(BUNDLED_BLAZEPOSE)


def ours(landmarker: BodyLandmarker, inputs: NDArray[np.float32]) -> Outputs:
    runs = [
        landmarker.session.run([LANDMARKS_OUTPUT, PRESENCE_OUTPUT, WORLD_OUTPUT], {landmarker.input_name: tensor[None]})
        for tensor in inputs
    ]
    return Outputs.of(*(np.stack([np.asarray(run[k])[0] for run in runs]) for k in range(3)))


def test_the_crops_are_people_to_the_reference(inputs: NDArray[np.float32], reference: Outputs) -> None:
    assert len(inputs) >= PETS_PEOPLE and inputs.dtype == np.float32 and inputs.min() >= 0.0 and inputs.max() <= 1.0
    assert (reference.presence > 0.5).all(), reference.presence


def test_the_bundled_onnx_gives_the_tflite_outputs(landmarker: BodyLandmarker, inputs: NDArray[np.float32], reference: Outputs) -> None:
    differences = largest_differences(ours(landmarker, inputs), reference)
    print(
        f"\nONNX Runtime vs TFLite on {len(inputs)} crops, largest differences: "
        + ", ".join(f"{k} {v:.2g}" for k, v in differences.items())
    )
    for quantity, tolerance in TOLERANCE.items():
        assert differences[quantity] <= tolerance, (quantity, differences)


@pytest.mark.parametrize("mistake", ["BGR", "0-255"])
def test_the_tolerances_would_catch_a_wrong_input(
    landmarker: BodyLandmarker, inputs: NDArray[np.float32], reference: Outputs, mistake: str
) -> None:
    """The comparison is not vacuous: fed swapped channels or unscaled pixels, the ONNX model
    is out of every tolerance."""
    wrong = np.ascontiguousarray(inputs[..., ::-1]) if mistake == "BGR" else inputs * 255.0
    differences = largest_differences(ours(landmarker, wrong), reference)
    print(f"\n{mistake} input, largest differences: " + ", ".join(f"{k} {v:.2g}" for k, v in differences.items()))
    for quantity in ("image_px", "world_m", "presence", "theta_deg"):
        assert differences[quantity] > TOLERANCE[quantity], (quantity, differences)
