from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.service.perception.bundled import BUNDLED_MODEL
from facing.service.perception.detectors.yolo import YoloDetector, letterbox
from tests.yolo_model import build_tiny_yolo

# In the 640×640 input of a 640×480 frame (scale 1, 80 px of grey above and below):
PERSON = (320.0, 320.0, 60.0, 180.0, 0, 0.9)  # frame box [290, 150, 60, 180]
DUPLICATE = (324.0, 322.0, 60.0, 180.0, 0, 0.6)  # the same person again, weaker: NMS removes it
CAR = (100.0, 300.0, 120.0, 80.0, 2, 0.95)  # not a person
FAINT = (500.0, 300.0, 40.0, 120.0, 0, 0.1)  # below the score threshold
CANDIDATES = [PERSON, DUPLICATE, CAR, FAINT]


@pytest.fixture(scope="module")
def yolo_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_tiny_yolo(tmp_path_factory.mktemp("yolo") / "tiny.onnx", CANDIDATES)


def white(width: int, height: int) -> np.ndarray:
    return np.full((height, width, 3), 255, dtype=np.uint8)


def test_letterbox_centres_the_frame_on_grey() -> None:
    boxed, scale, (pad_x, pad_y) = letterbox(white(640, 480), 640)
    assert boxed.shape == (640, 640, 3) and scale == 1.0 and (pad_x, pad_y) == (0.0, 80.0)
    assert (boxed[:80] == 114).all() and (boxed[80:560] == 255).all() and (boxed[560:] == 114).all()


def test_people_come_back_in_frame_pixels_once_each(yolo_path: Path) -> None:
    found = YoloDetector(yolo_path).detect(white(640, 480))
    assert found.boxes == pytest.approx(np.array([[290.0, 150.0, 60.0, 180.0]]), abs=0.01)
    mean_brightness = (480 * 255 + 160 * 114) / 640 / 255  # white frame, grey letterbox bands
    assert found.scores.tolist() == pytest.approx([0.9 * mean_brightness], abs=1e-3)


def test_a_bigger_frame_is_scaled_back(yolo_path: Path) -> None:
    found = YoloDetector(yolo_path).detect(white(1280, 960))  # scale 0.5
    assert found.boxes == pytest.approx(np.array([[580.0, 300.0, 120.0, 360.0]]), abs=0.05)


def test_the_image_reaches_the_model(yolo_path: Path) -> None:
    assert len(YoloDetector(yolo_path).detect(np.zeros((480, 640, 3), dtype=np.uint8))) == 0


def test_the_end_to_end_layout_is_read_too(tmp_path: Path) -> None:
    path = build_tiny_yolo(tmp_path / "e2e.onnx", CANDIDATES, end_to_end=True)
    found = YoloDetector(path).detect(white(640, 480))
    assert found.boxes == pytest.approx(np.array([[290.0, 150.0, 60.0, 180.0]]), abs=0.01)


def test_the_person_class_comes_from_the_model_names(tmp_path: Path) -> None:
    path = build_tiny_yolo(tmp_path / "names.onnx", CANDIDATES, names={0: "cat", 1: "dog", 2: "person"})
    detector = YoloDetector(path)
    assert detector.person_class == 2
    assert detector.detect(white(640, 480)).boxes == pytest.approx(np.array([[40.0, 180.0, 120.0, 80.0]]), abs=0.01)


def test_a_file_that_is_not_a_model_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not onnx")
    with pytest.raises(ValueError, match="not a loadable ONNX model"):
        YoloDetector(bad)


def test_the_orientation_net_is_not_a_yolo_model() -> None:
    bundled = BUNDLED_MODEL
    with pytest.raises(ValueError, match="Ultralytics export format"):
        YoloDetector(bundled)
