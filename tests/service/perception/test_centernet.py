"""The bundled CenterNet detector: real ONNX Runtime sessions on real frames."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.core.boxes import match_boxes
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detectors_for
from facing.service.perception.bundled import BUNDLED_CENTERNET, BUNDLED_MODEL
from facing.service.perception.detectors.centernet import INPUT_SIDE, CenterNetDetector, padded_input, person_boxes
from tests.frames import frame_rgb, gt_boxes

OPENCV_DATA = Path("/usr/share/doc/opencv-doc/examples/data")


@pytest.fixture(scope="module")
def centernet() -> CenterNetDetector:
    return CenterNetDetector(BUNDLED_CENTERNET)


def test_the_frame_keeps_its_shape_scaled_to_512_and_padded_right_and_bottom_to_multiples_of_32() -> None:
    tensor, scale = padded_input(np.full((576, 768, 3), 200, dtype=np.uint8))
    assert tensor.dtype == np.float32 and tensor.shape == (1, 384, INPUT_SIDE, 3) and scale == pytest.approx(512 / 768)
    assert (tensor[0] == 200).all()
    tensor, scale = padded_input(np.full((300, 100, 3), 9, dtype=np.uint8))  # tall: 512 × 171, padded to 192 wide
    assert tensor.shape == (1, 512, 192, 3) and scale == pytest.approx(512 / 300)
    assert (tensor[0, :, :171] == 9).all() and (tensor[0, :, 171:] == 0).all()


def test_people_are_the_heatmaps_peaks_with_their_boxes_in_frame_pixels() -> None:
    heatmap = np.zeros((24, 32), dtype=np.float32)
    sides = np.zeros((24, 32, 4), dtype=np.float32)
    heatmap[10, 8], sides[10, 8] = 0.9, (20, 100, 20, 100)  # a person 200 input px tall, centred on cell (8, 10)
    heatmap[10, 9] = 0.6  # its neighbour: not a peak
    heatmap[3, 20], sides[3, 20] = 0.1, (5, 50, 5, 50)  # too unsure
    heatmap[20, 28], sides[20, 28] = 0.8, (5, 10, 5, 10)  # 20 input px tall: 40 frame px at scale 0.5, kept
    heatmap[20, 2], sides[20, 2] = 0.8, (5, 10, 5, 9)  # 19 input px: 38 frame px, shorter than 40
    boxes, scores = person_boxes(heatmap, sides, scale=0.5, score_threshold=0.25, min_height=40.0, nms_iou=0.4)
    assert np.allclose(boxes, [[(32 - 20) / 0.5, (40 - 100) / 0.5, 80, 400], [(112 - 5) / 0.5, (80 - 10) / 0.5, 20, 40]])
    assert scores.tolist() == pytest.approx([0.9, 0.8])


def test_people_on_a_pets_frame_are_found(centernet: CenterNetDetector) -> None:
    found = centernet.detect(frame_rgb())
    truth = gt_boxes()
    matched = len(match_boxes(found.boxes, truth, min_iou=0.5))
    # Recall 0.91 and precision 0.93 over PETS (docs/benchmarks.md): on this frame of seven, 5 found.
    assert matched >= len(truth) - 2 and matched >= len(found) - 1
    assert found.keypoints is None


def test_close_people_that_hog_misses_are_found(centernet: CenterNetDetector) -> None:
    # opencv-doc's basketball1.png: two players filling the frame's height, the eye-level case.
    image = cv2.cvtColor(cv2.imread(str(OPENCV_DATA / "basketball1.png")), cv2.COLOR_BGR2RGB)
    found = centernet.detect(image)
    hog = detectors_for(load_settings([]))["hog"].detect(image)
    tall = found.boxes[found.boxes[:, 3] > 0.6 * image.shape[0]]
    assert len(tall) == 2 and len(hog) == 0
    assert sorted(tall[:, 0] + tall[:, 2] / 2) == pytest.approx([100, 545], abs=40)  # one at each side


def test_an_empty_frame_has_no_one(centernet: CenterNetDetector) -> None:
    assert len(centernet.detect(np.full((480, 640, 3), 127, dtype=np.uint8))) == 0


@settings(max_examples=12, deadline=None)
@given(width=st.integers(1, 2000), height=st.integers(1, 2000))
def test_a_frame_of_any_size_gives_boxes_inside_it(centernet: CenterNetDetector, width: int, height: int) -> None:
    image = cv2.resize(frame_rgb(), (width, height), interpolation=cv2.INTER_AREA)
    found = centernet.detect(image)
    assert found.boxes.shape == (len(found), 4) and np.isfinite(found.boxes).all()
    x, y, w, h = found.boxes.T if len(found) else np.zeros((4, 0))
    assert ((x >= 0) & (y >= 0) & (w >= 1) & (h >= 1) & (x + w <= width + 1e-6) & (y + h <= height + 1e-6)).all()


def test_files_that_are_not_the_model_are_refused(tmp_path: Path) -> None:
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a loadable ONNX model"):
        CenterNetDetector(junk)
    with pytest.raises(ValueError, match="not the MobileNetV3-CenterNet model"):
        CenterNetDetector(BUNDLED_MODEL)
