"""The bundled MoveNet detector: real ONNX Runtime sessions on real PETS frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.core.boxes import match_boxes
from facing.service.perception.bundled import BUNDLED_MOVENET
from facing.service.perception.detectors.movenet import KEYPOINT, MoveNetDetector, decode_output, padded_input
from tests.frames import frame_rgb, gt_boxes


@pytest.fixture(scope="module")
def movenet() -> MoveNetDetector:
    return MoveNetDetector(BUNDLED_MOVENET, size=512)


def test_the_frame_is_scaled_to_the_long_side_and_padded_to_multiples_of_32() -> None:
    tensor, scale, padded = padded_input(np.full((480, 640, 3), 200, dtype=np.uint8), 256)
    assert tensor.dtype == np.int32 and tensor.shape == (1, 192, 256, 3) and scale == 0.4 and padded == (192, 256)
    tensor, scale, padded = padded_input(np.full((576, 768, 3), 200, dtype=np.uint8), 256)
    assert padded == (192, 256) and tensor.shape == (1, 192, 256, 3)
    assert (tensor[0, :192, :256] == 200).all()
    tensor, _, padded = padded_input(np.full((300, 100, 3), 9, dtype=np.uint8), 256)  # 256 × 85 → padded to 96 wide
    assert padded == (256, 96) and (tensor[0, :, :85] == 9).all() and (tensor[0, :, 85:] == 0).all()


def test_the_output_is_read_back_into_frame_pixels() -> None:
    row = np.zeros(56, dtype=np.float32)
    row[3 * KEYPOINT["left_ankle"] : 3 * KEYPOINT["left_ankle"] + 3] = (0.75, 0.25, 0.9)  # y, x, score
    row[51:56] = (0.1, 0.2, 0.8, 0.4, 0.7)  # ymin, xmin, ymax, xmax, score
    faint = np.zeros(56, dtype=np.float32)
    faint[55] = 0.05
    boxes, scores, keypoints = decode_output(np.stack([row, faint])[None], scale=0.5, padded=(192, 256), score_threshold=0.2)
    assert len(boxes) == 1 and boxes[0].tolist() == pytest.approx([0.2 * 512, 0.1 * 384, 0.2 * 512, 0.7 * 384])
    assert scores.tolist() == pytest.approx([0.7])
    assert keypoints[0, KEYPOINT["left_ankle"]].tolist() == pytest.approx([0.25 * 512, 0.75 * 384, 0.9])


def test_people_on_a_pets_frame_are_found_with_their_keypoints(movenet: MoveNetDetector) -> None:
    found = movenet.detect(frame_rgb())
    truth = gt_boxes()
    matched = match_boxes(found.boxes, truth, min_iou=0.5)
    assert len(matched) >= min(len(truth), 6) - 1  # six output slots; one may be missed
    assert found.keypoints is not None and found.keypoints.shape == (len(found), 17, 3)
    for i, _ in matched:  # confident keypoints lie in or at the edge of their own box
        x, y, w, h = found.boxes[i]
        sure = found.keypoints[i][found.keypoints[i][:, 2] > 0.3]
        assert len(sure) >= 5
        assert ((sure[:, 0] > x - 0.2 * w) & (sure[:, 0] < x + 1.2 * w) & (sure[:, 1] > y - 0.1 * h) & (sure[:, 1] < y + 1.1 * h)).all()
        ankle_y = found.keypoints[i][[KEYPOINT["left_ankle"], KEYPOINT["right_ankle"]], 1].mean()
        nose_y = found.keypoints[i][KEYPOINT["nose"], 1]
        assert nose_y < y + 0.25 * h < ankle_y  # upright people: head at the top, feet at the bottom


def test_an_empty_frame_has_no_one(movenet: MoveNetDetector) -> None:
    found = movenet.detect(np.full((480, 640, 3), 127, dtype=np.uint8))
    assert len(found) == 0 and found.keypoints is not None and found.keypoints.shape == (0, 17, 3)


def test_a_smaller_input_misses_small_people_but_is_cheaper() -> None:
    small = MoveNetDetector(BUNDLED_MOVENET, size=256).detect(frame_rgb())
    large = MoveNetDetector(BUNDLED_MOVENET, size=512).detect(frame_rgb())
    truth = gt_boxes()
    assert len(match_boxes(small.boxes, truth, 0.5)) <= len(match_boxes(large.boxes, truth, 0.5))


def test_bad_sizes_and_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="multiple of 32"):
        MoveNetDetector(BUNDLED_MOVENET, size=250)
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a loadable ONNX model"):
        MoveNetDetector(junk)
    from facing.service.perception.bundled import BUNDLED_MODEL

    with pytest.raises(ValueError, match="not a MoveNet MultiPose model"):
        MoveNetDetector(BUNDLED_MODEL)  # the orientation net: float input, 8 outputs


def test_keypoints_found_in_a_strip_come_back_in_frame_pixels(movenet: MoveNetDetector) -> None:
    from facing.service.perception.strips import detect_in_strip, strip

    frame = frame_rgb()
    region = strip(frame.shape[1], 1, 2, overlap=80.0)  # the right half and a margin
    in_strip = detect_in_strip(movenet, frame, region)
    whole = movenet.detect(frame)
    assert in_strip.keypoints is not None and len(in_strip) > 0
    for box, keypoints in zip(in_strip.boxes, in_strip.keypoints):
        assert region.x0 <= box[0] and box[0] + box[2] <= region.x1
        pairs = match_boxes(whole.boxes, box[None], min_iou=0.5)
        if pairs:  # the same person seen in the whole frame: the same joints, to a few pixels
            same = whole.keypoints[pairs[0][0]]  # type: ignore[index]
            sure = (keypoints[:, 2] > 0.4) & (same[:, 2] > 0.4)
            assert np.median(np.abs(keypoints[sure, :2] - same[sure, :2])) < 6


def test_the_tallest_people_get_their_keypoints_again_from_their_own_crop(movenet: MoveNetDetector) -> None:
    refining = MoveNetDetector(BUNDLED_MOVENET, size=512, refine_people=2)
    plain, refined = movenet.detect(frame_rgb()), refining.detect(frame_rgb())
    assert plain.boxes == pytest.approx(refined.boxes) and plain.keypoints is not None and refined.keypoints is not None
    tallest = set(np.argsort(-plain.boxes[:, 3], kind="stable")[:2].tolist())
    for i in range(len(plain)):
        if i not in tallest:
            assert (refined.keypoints[i] == plain.keypoints[i]).all()
            continue
        assert not (refined.keypoints[i] == plain.keypoints[i]).all()
        sure = (refined.keypoints[i][:, 2] > 0.3) & (plain.keypoints[i][:, 2] > 0.3)
        # The same joints, found again at a few times the resolution: close, in frame pixels.
        assert (
            sure.sum() >= 5 and np.median(np.abs(refined.keypoints[i][sure, :2] - plain.keypoints[i][sure, :2])) < 0.1 * plain.boxes[i, 3]
        )
