"""The pipeline on the bundled model: serving cuts and classifies exactly as training did."""

from __future__ import annotations

import json
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from facing.core.boxes import parse_boxes
from facing.core.classifier import MAX_BATCH, ModelLoadError, OrientationClassifier
from facing.core.crop import MAX_REGION_SCALE
from facing.core.errors import InvalidBoxes
from facing.core.geometry import CameraModel
from facing.core.metrics import orientation_metrics
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE, BUNDLED_MODEL
from facing.service.perception.detectors.hog import HogDetector
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, analyse_frame, landmark_turn, tallest
from tests.frames import frame_rgb, gt_boxes, iou

# PETS09's camera, 7 m up: a view from above, where the net is weighed in for the small people it knows.
PETS_CAMERA = CameraModel(fx=800.0, fy=800.0, cx=384.0, cy=288.0, height_m=7.0, pitch_rad=0.6)


@pytest.fixture(scope="module")
def classifier() -> OrientationClassifier:
    return OrientationClassifier.load(BUNDLED_MODEL)


def test_given_boxes_skip_detection_and_keep_their_order(classifier: OrientationClassifier, video_path: Path) -> None:
    boxes = gt_boxes()
    analysis = analyse_frame(frame_rgb(), classifier, HogDetector(), KnownBoxes(boxes[::-1]))
    assert [p.box for p in analysis.persons] == [tuple(round(float(v), 2) for v in b) for b in boxes[::-1]]
    assert all(p.score is None for p in analysis.persons)
    assert analysis.timings_ms["detect"] == 0.0


@pytest.mark.slow
def test_the_default_detector_finds_people_in_a_real_frame(video_path: Path) -> None:
    detections = detector_for(load_settings([])).detect(frame_rgb())
    truth = gt_boxes()
    overlap = iou(detections.boxes, truth)
    # With the calibrated boxes most people are found at the benchmark's IoU ≥ 0.5.
    assert np.sum(overlap.max(axis=0) >= 0.5) >= len(truth) // 2
    assert np.mean(overlap.max(axis=1) >= 0.5) >= 0.6


def test_a_blank_frame_has_nobody(classifier: OrientationClassifier) -> None:
    blank = np.full((480, 640, 3), 90, dtype=np.uint8)
    assert analyse_frame(blank, classifier, HogDetector()).persons == []


@pytest.mark.slow
def test_the_pipeline_reproduces_the_model_cards_val_metrics(classifier: OrientationClassifier, pets_dir: Path, video_path: Path) -> None:
    """Every val box through the service's own path gives the numbers the card states."""
    val = pets.split_labels(pets.load_labels(pets_dir), "val")
    frames = pets.read_frames(video_path, set(int(f) for f in np.unique(val.frame)))
    probabilities = np.zeros((len(val), 8))
    for frame in np.unique(val.frame):
        rows = np.flatnonzero(val.frame == frame)
        analysis = analyse_frame(frames[int(frame)], classifier, HogDetector(), KnownBoxes(val.box[rows]))
        probabilities[rows] = [p.orientation.probabilities for p in analysis.persons]
    measured = orientation_metrics(probabilities, val.label, val.theta_deg)
    card = json.loads(classifier.metadata["facing.metrics"])["val"]
    assert measured.count == card["count"]
    assert measured.top1 == pytest.approx(card["top1"], abs=0.005)
    assert measured.mae_continuous_deg == pytest.approx(card["mae_continuous_deg"], abs=0.5)


def test_a_model_without_facing_metadata_is_refused(tmp_path: Path) -> None:
    import onnx

    model = onnx.load(str(BUNDLED_MODEL))
    del model.metadata_props[:]
    stripped = tmp_path / "stripped.onnx"
    onnx.save(model, str(stripped))
    with pytest.raises(ModelLoadError, match="metadata"):
        OrientationClassifier.load(stripped)


def test_classifier_describes_its_model(classifier: OrientationClassifier) -> None:
    described = classifier.describe()
    assert described["config"]["input_size"] == 32 and "val" in described["metrics"]


@pytest.mark.slow
def test_the_haar_detector_finds_someone_in_a_real_frame(video_path: Path) -> None:
    settings = load_settings(["--detectors.default", "haar"])
    detections = detector_for(settings).detect(frame_rgb())
    assert len(detections) > 0
    assert iou(detections.boxes, gt_boxes()).max() >= 0.5


@pytest.mark.parametrize("grayscale", [True, False])
def test_hog_finds_the_walking_people_on_grey_and_on_colour(grayscale: bool) -> None:
    from facing.core.boxes import BoxCalibration, match_boxes
    from facing.service.config.settings import Settings
    from facing.service.perception.detectors.hog import DETECTOR as HOG
    from tests.frames import frame_rgb, gt_boxes

    calibration = BoxCalibration(*Settings().detectors.own(HOG).box_calibration)
    found = HogDetector(grayscale=grayscale, calibration=calibration).detect(frame_rgb())
    truth = gt_boxes()
    assert len(match_boxes(found.boxes, truth, min_iou=0.5)) > len(truth) / 2  # 5 of 7 on grey, 4 on colour


def test_keypoints_are_weighed_in_only_where_the_detector_gives_them(classifier: OrientationClassifier, video_path: Path) -> None:
    from facing.service.perception.bundled import BUNDLED_MOVENET
    from facing.service.perception.detectors.movenet import MoveNetDetector
    from facing.service.perception.keypoint_orientation import fuse

    movenet = MoveNetDetector(BUNDLED_MOVENET, size=512)
    fused = analyse_frame(frame_rgb(), classifier, movenet)
    alone = analyse_frame(frame_rgb(), classifier, movenet, keypoint_kappa=0.0)
    boxes = np.array([p.box for p in fused.persons])
    given = analyse_frame(frame_rgb(), classifier, movenet, KnownBoxes(boxes))
    assert len(fused.persons) >= 4
    for f, a, g in zip(fused.persons, alone.persons, given.persons):
        assert f.keypoints is not None and len(f.keypoints) == 17 and g.keypoints is None
        assert a.orientation.keypoint_deg is None and g.orientation.keypoint_deg is None
        assert a.orientation.probabilities == pytest.approx(g.orientation.probabilities, abs=1e-5)
        assert f.orientation.keypoint_deg is not None
        expected = fuse(np.array(a.orientation.probabilities), f.orientation.keypoint_deg)
        assert f.orientation.probabilities == pytest.approx(expected.tolist(), abs=1e-4)


FINITE = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    boxes=st.lists(st.tuples(FINITE, FINITE, FINITE, FINITE) | st.tuples(*[st.floats(-2000, 4000)] * 4), min_size=1, max_size=4),
    scale=st.sampled_from([1, 2, 4]),
)
def test_any_finite_boxes_are_refused_or_classified_within_a_memory_bound(
    classifier: OrientationClassifier, boxes: list[tuple[float, float, float, float]], scale: int
) -> None:
    image = np.ascontiguousarray(frame_rgb()[::scale, ::scale])  # 768 × 576 at full scale
    height, width = image.shape[:2]
    tracemalloc.start()
    try:
        try:
            given_boxes = parse_boxes(json.dumps(boxes), width, height, max_boxes=8)
        except InvalidBoxes as refused:
            assert str(refused).startswith("box ")  # it says which box and why
            return
        analysis = analyse_frame(image, classifier, HogDetector(), KnownBoxes(given_boxes))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(analysis.persons) == len(boxes)
    # The regression: a 15000 px box made a 1.1 GB crop of a 768 × 576 frame.
    assert peak <= (MAX_REGION_SCALE + 1) * image.nbytes + 256 * 1024, f"{peak} bytes for boxes {boxes}"


@pytest.mark.parametrize("box", [[0, 0, 3000, 3000], [767.9, 10, 1, 1], [-40, 500, 60, 200], [-3000, -3000, 3001, 3001]])
def test_boxes_at_the_limits_of_what_is_accepted_give_a_crop(classifier: OrientationClassifier, box: list[float]) -> None:
    # The largest accepted, a sliver of a pixel inside, one over a corner, one reaching in from far away.
    image = frame_rgb()
    given_boxes = parse_boxes(json.dumps([box]), image.shape[1], image.shape[0], max_boxes=8)
    assert len(analyse_frame(image, classifier, HogDetector(), KnownBoxes(given_boxes)).persons) == 1


def test_many_crops_are_classified_in_bounded_batches_with_the_same_answers(classifier: OrientationClassifier) -> None:
    rng = np.random.default_rng(5)
    crops = rng.integers(0, 256, (MAX_BATCH * 3 + 5, 32, 32, 3), dtype=np.uint8)
    together = classifier.classify(crops)
    one_by_one = np.concatenate([classifier.classify(crops[i : i + 1]) for i in range(len(crops))])
    assert together.shape == (len(crops), 8)
    np.testing.assert_allclose(together, one_by_one, atol=1e-6)
    assert classifier.classify(crops[:0]).shape == (0, 8)


@given(heights=st.lists(st.floats(1.0, 900.0), max_size=12), count=st.integers(0, 14))
def test_the_tallest_people_are_picked_tallest_first(heights: list[float], count: int) -> None:
    boxes = np.array([[0.0, 0.0, 10.0, h] for h in heights]).reshape(-1, 4)
    picked = tallest(boxes, count)
    assert len(picked) == min(count, len(heights)) and len(set(picked)) == len(picked)
    assert [heights[i] for i in picked] == sorted((heights[i] for i in picked), reverse=True)
    left_out = set(range(len(heights))) - set(picked)
    assert all(heights[i] <= min(heights[j] for j in picked) for i in left_out) if picked else True


@pytest.fixture(scope="module")
def landmarker() -> BodyLandmarker:
    return BodyLandmarker.load(BUNDLED_BLAZEPOSE)


def test_given_boxes_get_landmarks_for_the_tallest_and_the_net_for_the_rest(
    classifier: OrientationClassifier, landmarker: BodyLandmarker, video_path: Path
) -> None:
    boxes = gt_boxes()
    pass_ = LandmarkPass(landmarker, 2)
    analysis = analyse_frame(frame_rgb(), classifier, HogDetector(), KnownBoxes(boxes), landmarks=pass_, camera=PETS_CAMERA)
    eye_level = analyse_frame(frame_rgb(), classifier, HogDetector(), KnownBoxes(boxes), landmarks=pass_)
    read = set(tallest(boxes, 2))
    for i, (person, level) in enumerate(zip(analysis.persons, eye_level.persons)):
        orientation = person.orientation
        if i in read:
            assert orientation.landmark_deg is not None and 0 <= orientation.landmark_deg < 360
            assert orientation.landmark_confidence is not None and 0 <= orientation.landmark_confidence <= 1
            # PETS people, seen from above, are under the net's size limit: both count; at eye level the landmarks alone.
            assert orientation.sources == ("net", "landmarks") and level.orientation.sources == ("landmarks",)
            assert level.orientation.landmark_deg == orientation.landmark_deg
        else:
            assert orientation.landmark_deg is None and orientation.sources == ("net",)
            assert level.orientation == orientation  # no landmarks: the net is all there is, in any view
        assert abs(sum(orientation.probabilities) - 1) < 1e-4
    assert analysis.timings_ms["landmarks"] > 0
    alone = analyse_frame(frame_rgb(), classifier, HogDetector(), KnownBoxes(boxes))
    assert "landmarks" not in alone.timings_ms
    for i in set(range(len(boxes))) - read:  # the people without landmarks answer as without the pass
        assert analysis.persons[i].orientation == alone.persons[i].orientation


def test_a_person_taller_than_the_net_knows_is_answered_by_the_landmarks(
    classifier: OrientationClassifier, landmarker: BodyLandmarker, video_path: Path
) -> None:
    # A PETS person scaled up fourfold: 300 px and more, as a person near a robot.
    x, y, w, h = gt_boxes()[0]
    frame = frame_rgb()
    crop = frame[int(y) - 10 : int(y + h) + 10, int(x) - 10 : int(x + w) + 10]
    large = np.ascontiguousarray(np.kron(crop, np.ones((4, 4, 1), dtype=np.uint8)))
    box = np.array([[40.0, 40.0, w * 4, h * 4]])
    person = analyse_frame(large, classifier, HogDetector(), KnownBoxes(box), landmarks=LandmarkPass(landmarker, 1)).persons[0]
    assert person.orientation.sources == ("landmarks",)
    assert person.orientation.landmark_deg is not None
    assert person.orientation.class_ == int(np.argmax(person.orientation.probabilities))


@given(heights=st.lists(st.floats(1.0, 900.0), min_size=1, max_size=10), people=st.integers(1, 6), per_frame=st.integers(1, 6))
def test_in_turn_every_one_of_the_tallest_is_read_within_ceil_people_over_share_frames(
    heights: list[float], people: int, per_frame: int
) -> None:
    boxes = np.array([[0.0, 0.0, 10.0, h] for h in heights])
    candidates = tallest(boxes, people)
    frames = -(-len(candidates) // per_frame)
    read: set[int] = set()
    for turn in range(frames):
        chosen = landmark_turn(boxes, people, per_frame, turn)
        assert len(chosen) == min(per_frame, len(candidates)) and set(chosen) <= set(candidates)
        read |= set(chosen)
    assert read == set(candidates)
    assert landmark_turn(boxes, people, None, 5) == candidates


def test_a_rest_landmark_budget_reads_the_tallest_first_and_stops_when_it_is_spent(landmarker: BodyLandmarker, video_path: Path) -> None:
    boxes = gt_boxes()
    frame = frame_rgb()
    order = tallest(boxes, len(boxes))
    unbounded = LandmarkPass(landmarker, people=len(boxes)).read(boxes, time.perf_counter(), lambda _: frame)
    assert list(unbounded) == order  # no budget: every chosen person, tallest first
    roomy = LandmarkPass(landmarker, people=len(boxes), budget_ms=1e6).read(boxes, time.perf_counter(), lambda _: frame)
    assert list(roomy) == order
    # A budget already spent when the pass begins still reads the tallest person, and no one else.
    spent = LandmarkPass(landmarker, people=len(boxes), budget_ms=1.0).read(boxes, time.perf_counter() - 1.0, lambda _: frame)
    assert list(spent) == order[:1]
    assert spent[order[0]].theta_deg == unbounded[order[0]].theta_deg
    # The people count still caps it.
    assert list(LandmarkPass(landmarker, people=2, budget_ms=1e6).read(boxes, time.perf_counter(), lambda _: frame)) == order[:2]


def test_crops_are_read_each_in_its_own_image(landmarker: BodyLandmarker, video_path: Path) -> None:
    frame = frame_rgb()
    boxes = gt_boxes()[:2]
    crops = [np.ascontiguousarray(frame[int(y) : int(y + h), int(x) : int(x + w)]) for x, y, w, h in boxes]
    whole = np.array([[0.0, 0.0, c.shape[1], c.shape[0]] for c in crops])
    read = LandmarkPass(landmarker, people=2).read(whole, time.perf_counter(), lambda i: crops[i])
    for i in range(2):
        assert read[i].theta_deg == landmarker.landmarks(crops[i], whole[i]).theta_deg


def test_a_stream_s_due_order_picks_its_share_among_the_tallest() -> None:
    from facing.service.perception.pipeline import landmark_due

    boxes = np.array([[0, 0, 10, 100], [0, 0, 10, 50], [0, 0, 10, 80], [0, 0, 10, 20]], dtype=np.float64)
    assert landmark_due(boxes, people=3, per_frame=2, order=[3, 1, 0, 2]) == [1, 0]  # 3 is not among the 3 tallest
    assert landmark_due(boxes, people=4, per_frame=None, order=[3, 1, 0, 2]) == [3, 1, 0, 2]
    assert landmark_due(boxes, people=4, per_frame=0, order=[2, 0]) == [2]  # a share is at least one
