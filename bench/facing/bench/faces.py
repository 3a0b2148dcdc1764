"""Faces: BlazeFace (MediaPipe's short-range face detector), as ONNX, on a square around a head.

The shoulder line tells a torso's axis but not which way along it the person faces; a face seen
says the front is toward the camera. BlazeFace takes a 128 × 128 RGB image in [−1, 1] and scores
896 anchors (a 16 × 16 grid with 2 anchors a cell, an 8 × 8 grid with 6), each with a box and six
keypoints (eyes, nose tip, mouth, ears) as offsets from the anchor's centre in input pixels
(MediaPipe's ``face_detection_short_range.pbtxt``: ``SsdAnchorsCalculator`` with fixed anchor
sizes, ``TensorsToDetectionsCalculator`` with x before y, scale 128, sigmoid scores clipped at
±100). ``scripts/convert_blazeface`` makes the ONNX file from the TFLite release.

Question G of ``docs/variants.md`` (the face turns front–back swaps) measured it and did not take
it: faces are "found" on the backs of heads, so it lives with the benchmark that reruns the question,
not in the service, and its model is not bundled.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from facing.core.onnx_sessions import OnnxOptions, open_session
from facing.service.perception.landmarks import Region, sigmoid

FACE_INPUT = 128
SCORE_CLIP = 100.0
FACE_KEYPOINTS = 6
# (grid side, anchors per cell): the 8-px stride's layer, then the three 16-px stride layers merged.
ANCHOR_GRIDS = ((16, 2), (8, 6))


def face_anchors() -> NDArray[np.float64]:
    """The 896 anchor centres (x, y) in [0, 1] of the input, in the model's output order."""
    centres = []
    for side, per_cell in ANCHOR_GRIDS:
        for y in range(side):
            for x in range(side):
                centres += [((x + 0.5) / side, (y + 0.5) / side)] * per_cell
    return np.array(centres, dtype=np.float64)


@dataclass(frozen=True)
class Face:
    """The best face in a square: its score, its box (x, y, w, h) and six keypoints, frame pixels."""

    score: float
    box: tuple[float, float, float, float]
    keypoints: NDArray[np.float64]  # 6 × 2


class FaceDetector:
    def __init__(self, session: ort.InferenceSession) -> None:
        inputs, outputs = session.get_inputs(), session.get_outputs()
        shapes = sorted((list(o.shape[1:]), o.name) for o in outputs)
        if len(inputs) != 1 or list(inputs[0].shape[1:]) != [FACE_INPUT, FACE_INPUT, 3] or [s for s, _ in shapes] != [[896, 1], [896, 16]]:
            raise ValueError(
                f"not a BlazeFace short-range model: inputs {[i.shape for i in inputs]}, outputs {[o.shape for o in outputs]}"
                f" (expected one 1×{FACE_INPUT}×{FACE_INPUT}×3 input, 1×896×1 scores and 1×896×16 boxes)"
            )
        self.session = session
        self.input_name = inputs[0].name
        self.scores_name, self.boxes_name = shapes[0][1], shapes[1][1]
        self.anchors = face_anchors()

    @classmethod
    def load(cls, path: Path, onnx: OnnxOptions | None = None) -> FaceDetector:
        return cls(open_session(path, onnx))

    @staticmethod
    def input_tensor(image: NDArray[np.uint8], square: Region) -> NDArray[np.float32]:
        """The square of ``image`` (RGB) as the model takes it: 1 × 128 × 128 × 3 in [−1, 1]; outside
        the frame black (−1), as MediaPipe pads its zeros before scaling."""
        cut = cv2.warpAffine(
            image,
            square.to_input(FACE_INPUT),
            (FACE_INPUT, FACE_INPUT),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        return (cut.astype(np.float32) / 127.5 - 1.0)[None]

    def best_face(self, image: NDArray[np.uint8], square: Region) -> Face:
        """The highest-scoring anchor's face in ``square`` (whatever its score)."""
        scores, boxes = self.session.run([self.scores_name, self.boxes_name], {self.input_name: self.input_tensor(image, square)})
        logits = np.clip(np.asarray(scores, dtype=np.float64).reshape(-1), -SCORE_CLIP, SCORE_CLIP)
        best = int(np.argmax(logits))
        raw = np.asarray(boxes, dtype=np.float64).reshape(-1, 16)[best]
        anchor = self.anchors[best] * FACE_INPUT
        centre = raw[0:2] + anchor
        half = raw[2:4] / 2
        corner = square.to_frame((centre - half)[None], FACE_INPUT)[0]
        size = raw[2:4] * square.side / FACE_INPUT
        keypoints = square.to_frame(raw[4 : 4 + 2 * FACE_KEYPOINTS].reshape(FACE_KEYPOINTS, 2) + anchor, FACE_INPUT)
        score = float(sigmoid(logits[best]))
        return Face(score, (float(corner[0]), float(corner[1]), float(size[0]), float(size[1])), keypoints)


# docs/variants.md, question G: fixed before it was measured, not fitted.
HEAD_SQUARE_SHARE = 0.4  # the head square's side in the person box's height
FACE_FOUND_SCORE = 0.5
MIN_HEAD_SQUARE_PX = 48.0  # the smallest head square whose missing face counts (G3)
FACE_LANDMARKS = slice(0, 11)  # BlazePose's nose, eyes, ears and mouth


def head_square(landmarks_xy: NDArray[np.floating], box_height: float) -> Region:
    """The square the face detector looks at: centred on BlazePose's face landmarks (frame pixels)."""
    centre = np.asarray(landmarks_xy, dtype=np.float64)[FACE_LANDMARKS].mean(axis=0)
    return Region(float(centre[0]), float(centre[1]), max(HEAD_SQUARE_SHARE * float(box_height), 1.0))


def face_turned_theta(theta_deg: float, face_score: float, square_side: float, converse: bool) -> float:
    """θ with the front–back swap (θ ↔ 180° − θ) undone where the face says so: a face found and θ
    behind turns θ to the front; with ``converse``, no face in a head square large enough to
    show one and θ in front turns it to the back."""
    theta = float(theta_deg) % 360.0
    behind = 90.0 < theta < 270.0
    in_front = theta < 90.0 or theta > 270.0
    if face_score >= FACE_FOUND_SCORE and behind:
        return (180.0 - theta) % 360.0
    if converse and face_score < FACE_FOUND_SCORE and square_side >= MIN_HEAD_SQUARE_PX and in_front:
        return (180.0 - theta) % 360.0
    return theta
