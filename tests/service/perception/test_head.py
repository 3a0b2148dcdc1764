"""The learned head as the service loads and pools it (facing.service.perception.head).

The heads here are trained in the test on made-up features and exported as ``facing train-head``
exports the bundled one, then read by the service's own loader on a real PETS frame.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import pytest

from facing.bench.eyelevel import load_images, load_persons, training_dir
from facing.core.classifier import OrientationClassifier
from facing.core.crop import cut_crops
from facing.core.geometry import CameraModel
from facing.core.head_inputs import FEATURES
from facing.core.orientation import angle_from_probabilities, circular_difference_deg, pooled_probabilities
from facing.model.head import HeadInputs, HeadTraining, export_head_onnx, head_probabilities, train_head
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE, BUNDLED_HEAD, BUNDLED_MODEL
from facing.service.perception.head import HEAD_METADATA_KEY, OrientationHead
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, analyse_crops, analyse_frame, tallest
from tests.frames import frame_rgb, gt_boxes


def made_head(tmp_path: Path, appearance: bool, weight: float = 0.5) -> tuple[OrientationHead, object]:
    rng = np.random.default_rng(0)
    features = rng.normal(0, 1, (64, FEATURES)).astype(np.float32)
    crops = rng.integers(0, 255, (64, 128, 64, 3)).astype(np.uint8) if appearance else None
    theta = rng.uniform(0, 360, 64)
    net = train_head(HeadInputs.of(features, crops), theta, HeadTraining(epochs=2))
    path = tmp_path / f"head-{appearance}.onnx"
    meta = {"variant": "H2" if appearance else "H1", "weight": weight, "appearance": appearance}
    export_head_onnx(net, path, {HEAD_METADATA_KEY: json.dumps(meta)})
    return OrientationHead.load(path), net


@pytest.fixture(scope="module")
def route() -> tuple[OrientationClassifier, BodyLandmarker, np.ndarray, np.ndarray]:
    return OrientationClassifier.load(BUNDLED_MODEL), BodyLandmarker.load(BUNDLED_BLAZEPOSE), frame_rgb(), gt_boxes()[:3]


@pytest.mark.parametrize("appearance", [False, True])
def test_a_heads_probabilities_are_pooled_into_every_person_whose_landmarks_are_read(
    tmp_path: Path, route: tuple[OrientationClassifier, BodyLandmarker, np.ndarray, np.ndarray], appearance: bool
) -> None:
    classifier, landmarker, image, boxes = route
    head, _ = made_head(tmp_path, appearance, weight=0.4)
    detector = detector_for(load_settings([]), "hog")
    known = KnownBoxes(boxes)
    without = analyse_frame(image, classifier, detector, known, 0.0, LandmarkPass(landmarker, people=2))
    with_head = analyse_frame(image, classifier, detector, known, 0.0, LandmarkPass(landmarker, people=2, head=head))
    net = classifier.classify(cut_crops(image, boxes, classifier.config))
    read = {i: landmarker.landmarks(image, boxes[i]) for i in tallest(boxes, 2)}
    expected = head.probabilities({i: image for i in read}, boxes, net, read)
    for i, (a, b) in enumerate(zip(without.persons, with_head.persons)):
        if i in read:
            assert b.orientation.sources == (*a.orientation.sources, "head")
            pooled = pooled_probabilities(np.array(a.orientation.probabilities), expected[i], 0.4)
            np.testing.assert_allclose(b.orientation.probabilities, pooled, atol=2e-6)
            assert b.orientation.class_ == int(np.argmax(pooled))
        else:  # no landmarks, no head: the net's answer as before
            assert b.orientation == a.orientation
    assert "head" in with_head.timings_ms


def test_the_loader_gives_what_the_trained_head_gives(tmp_path: Path) -> None:
    head, net = made_head(tmp_path, appearance=True)
    rng = np.random.default_rng(1)
    features = rng.normal(0, 1, (5, FEATURES)).astype(np.float32)
    crops = rng.integers(0, 255, (5, 128, 64, 3)).astype(np.uint8)
    feeds = {"features": features, "crops": np.ascontiguousarray(crops.astype(np.float32).transpose(0, 3, 1, 2) / 255.0)}
    exported = head.session.run(["probabilities"], feeds)[0]
    np.testing.assert_allclose(exported, head_probabilities(net, features, crops), atol=1e-5)  # type: ignore[arg-type]
    assert head.card.variant == "H2" and head.card.weight == 0.5 and head.card.appearance


def test_crops_get_the_head_as_frames_do(
    tmp_path: Path, route: tuple[OrientationClassifier, BodyLandmarker, np.ndarray, np.ndarray]
) -> None:
    classifier, landmarker, image, boxes = route
    head, _ = made_head(tmp_path, appearance=True)
    x, y, w, h = (int(v) for v in boxes[0])
    crop = image[max(y, 0) : y + h, max(x, 0) : x + w]
    [plain] = analyse_crops([crop], classifier, LandmarkPass(landmarker, people=1))
    [headed] = analyse_crops([crop], classifier, LandmarkPass(landmarker, people=1, head=head))
    assert headed.sources == (*plain.sources, "head") and headed.probabilities != plain.probabilities


def test_a_file_that_is_no_head_or_reads_other_features_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a Facing orientation head"):
        OrientationHead.load(BUNDLED_MODEL)
    head, _ = made_head(tmp_path, appearance=False)
    model = onnx.load(str(tmp_path / "head-False.onnx"))
    model.metadata_props[0].value = json.dumps({"variant": "H2", "weight": 0.5, "appearance": True})
    lying = tmp_path / "lying.onnx"
    onnx.save(model, str(lying))
    with pytest.raises(ValueError, match="its card says"):
        OrientationHead.load(lying)


def test_a_camera_that_looks_down_on_people_leaves_the_head_out(
    tmp_path: Path, route: tuple[OrientationClassifier, BodyLandmarker, np.ndarray, np.ndarray]
) -> None:
    classifier, landmarker, image, boxes = route
    head, _ = made_head(tmp_path, appearance=False)
    detector = detector_for(load_settings([]), "hog")
    pets_camera = CameraModel(fx=800.0, fy=800.0, cx=384.0, cy=288.0, height_m=7.0, pitch_rad=0.6)
    eye_level = CameraModel(fx=800.0, fy=800.0, cx=384.0, cy=288.0, height_m=1.2, pitch_rad=0.0)
    for camera, headed in ((pets_camera, False), (eye_level, True), (None, True)):
        analysis = analyse_frame(image, classifier, detector, KnownBoxes(boxes), 0.0, LandmarkPass(landmarker, people=3, head=head), camera)
        assert all(("head" in p.orientation.sources) == headed for p in analysis.persons), camera


def test_the_bundled_head_reads_real_people_in_a_mirror_as_the_mirrored_class(
    route: tuple[OrientationClassifier, BodyLandmarker, np.ndarray, np.ndarray],
) -> None:
    # Real people of the training set, each read straight and in the image flipped left–right: the
    # head learnt with half of each batch mirrored, so the mirror image must mostly read as the
    # mirrored class (k ↔ (8 − k) mod 8, orientation.md), and its θ as 360° − θ.
    classifier, landmarker, _, _ = route
    head = OrientationHead.load(BUNDLED_HEAD)
    persons = load_persons(training_dir())
    chosen = np.flatnonzero(persons.box[:, 3] >= 150)[::12][:40]
    agree, gaps = 0, []
    for i in chosen:
        image = load_images(training_dir(), [persons.image[i]])[persons.image[i]]
        box = persons.box[i]
        flipped = np.ascontiguousarray(image[:, ::-1])
        flipped_box = np.array([image.shape[1] - box[0] - box[2], box[1], box[2], box[3]])
        answers = []
        for frame, b in ((image, box), (flipped, flipped_box)):
            boxes = b[None].astype(np.float64)
            net = classifier.classify(cut_crops(frame, boxes, classifier.config))
            read = {0: landmarker.landmarks(frame, boxes[0])}
            answers.append(head.probabilities({0: frame}, boxes, net, read)[0])
        straight, mirrored = answers
        assert straight.sum() == pytest.approx(1.0, abs=1e-5) and mirrored.sum() == pytest.approx(1.0, abs=1e-5)
        agree += int(np.argmax(mirrored)) == (8 - int(np.argmax(straight))) % 8
        gaps.append(abs(float(circular_difference_deg(angle_from_probabilities(mirrored), 360.0 - angle_from_probabilities(straight)))))
    assert agree / len(chosen) >= 0.7, f"{agree} of {len(chosen)} read as the mirrored class"
    assert float(np.median(gaps)) < 25.0
