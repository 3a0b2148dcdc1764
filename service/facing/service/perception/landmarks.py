"""3D body landmarks: BlazePose GHUM (MediaPipe's pose landmark model, full), bundled as ONNX.

BlazePose sees one person in a square region of the frame and gives 33 body landmarks twice:
in the region's pixels, and as metric "world" coordinates centred between the hips, in the
camera's axes (x right, y down, z away). The shoulders' 3D line gives the torso's facing on the
ground plane (``torso_theta``), so θ comes without a 2D guess at depth; it is what wins at eye
level, where people are large and the net's 32×32 crop loses their faces.

The region is found as MediaPipe's pipeline finds it (``pose_landmark_by_roi``): a square around
the person, upright unless landmarks say otherwise, cut with a zero border, scaled to 256×256 and
to [0, 1]. MediaPipe centres it on the hips and sizes it by the body's extent from its own detector
or from the previous frame's alignment landmarks (33: between the hips, 34: the body's reach),
turned so that the body is upright, and grown by 1.25. Here the first region comes from a person
box (any detector's, or the client's): centred on the box, its longer side × ``BOX_SCALE``; a
second pass may then re-cut it from the first pass's alignment landmarks (``refine``).

The model's outputs (tf2onnx names): ``Identity`` 1 × 195, 39 × (x, y, z, visibility, presence)
with x, y in input pixels and the last two as logits; ``Identity_1`` 1 × 1, the probability that
a person is there at all; ``Identity_4`` 1 × 117, 39 × 3 world landmarks in metres. The bundled
file keeps only these (the segmentation mask and heatmaps are cut away: 15 ms instead of 26 ms).
``scripts/convert_blazepose`` makes it from the TFLite release (Apache 2.0) and says where from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from facing.core.onnx_sessions import OnnxOptions, open_session
from facing.core.orientation import BLAZEPOSE_SHOULDERS, shoulder_theta

INPUT_SIZE = 256
BOX_SCALE = 1.25  # the region's side in the person box's longer side, MediaPipe's growth of its own rects
ROI_SCALE = 1.25  # MediaPipe's growth of the circle its alignment landmarks span
BODY_LANDMARKS = 33
HIP_CENTRE, BODY_REACH = 33, 34  # the alignment landmarks
LANDMARKS_OUTPUT, PRESENCE_OUTPUT, WORLD_OUTPUT = "Identity", "Identity_1", "Identity_4"
# BlazePose's left/right landmark pairs (eyes, ears, mouth, then the body from the shoulders
# down): a pass on a mirrored region reads the person's left side as their right.
MIRROR_PAIRS = ((1, 4), (2, 5), (3, 6), (7, 8), (9, 10), *((k, k + 1) for k in range(11, 33, 2)))


def mirror_index(count: int) -> list[int]:
    """The landmark order that swaps each left landmark with its right one (the rest stay)."""
    order = list(range(count))
    for left, right in MIRROR_PAIRS:
        order[left], order[right] = right, left
    return order


@dataclass(frozen=True)
class Region:
    """A square of the frame the model looks at: centre and side in pixels, rotation in radians,
    clockwise as the image is seen (y down), as MediaPipe's ``NormalizedRect.rotation``: a region
    turned by a positive angle has its top toward the image's upper right."""

    centre_x: float
    centre_y: float
    side: float
    rotation: float = 0.0

    def to_input(self, size: int = INPUT_SIZE) -> NDArray[np.float64]:
        """The 2 × 3 affine map from frame pixels to a model's size × size input (BlazePose's 256)."""
        scale = size / self.side
        cos, sin = math.cos(self.rotation), math.sin(self.rotation)
        # input = scale · R(-rotation) · (frame - centre) + size / 2
        linear = scale * np.array([[cos, sin], [-sin, cos]])
        offset = size / 2 - linear @ np.array([self.centre_x, self.centre_y])
        return np.hstack([linear, offset[:, None]])

    def to_frame(self, input_xy: NDArray[np.floating], size: int = INPUT_SIZE) -> NDArray[np.float64]:
        """Points in the model's input pixels back in frame pixels."""
        forward = self.to_input(size)
        linear, offset = forward[:, :2], forward[:, 2]
        return np.asarray((np.asarray(input_xy, dtype=np.float64) - offset) @ np.linalg.inv(linear).T, dtype=np.float64)


def region_from_box(box: NDArray[np.floating] | tuple[float, float, float, float]) -> Region:
    x, y, w, h = (float(v) for v in box)
    return Region(x + w / 2, y + h / 2, max(w, h, 1.0) * BOX_SCALE)


def region_from_alignment(hip_centre: NDArray[np.floating], reach: NDArray[np.floating]) -> Region:
    """MediaPipe's region from its two alignment landmarks (frame pixels): centred between the
    hips, a circle through the body's reach grown by 1.25, turned so that reach is straight up."""
    dx, dy = (float(v) for v in np.asarray(reach, dtype=np.float64) - np.asarray(hip_centre, dtype=np.float64))
    radius = math.hypot(dx, dy)
    # MediaPipe: rotation = target (90°) − atan2(−dy, dx), normalised; y points down in images.
    rotation = math.remainder(math.pi / 2 - math.atan2(-dy, dx), 2 * math.pi)
    return Region(float(hip_centre[0]), float(hip_centre[1]), max(2 * radius * ROI_SCALE, 1.0), rotation)


def sigmoid(x: NDArray[np.floating]) -> NDArray[np.float64]:
    return np.asarray(1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64))), dtype=np.float64)


@dataclass(frozen=True)
class BodyLandmarks:
    """One person's landmarks and the θ they give."""

    region: Region
    image_xy: NDArray[np.float64]  # 33 × 2, frame pixels
    world: NDArray[np.float64]  # 33 × 3 metres, hips at the origin, the camera's axes (x right, y down, z away)
    visibility: NDArray[np.float64]  # 33, the probability that each landmark is seen, not hidden
    presence: float  # the probability that a person is in the region at all
    theta_deg: float | None  # the shoulder line's θ (torso_theta); None where the shoulders coincide
    confidence: float  # presence × the shoulders' lesser visibility: how far θ can be trusted


def torso_theta(world: NDArray[np.floating]) -> float | None:
    """θ in degrees, [0, 360), from world landmarks (optical axes): the ground-plane normal of the
    shoulder line, against the camera straight in front; None where the shoulders coincide.

    orientation.md's joints rule (the normal of the neck and both hips) is the right rule for
    motion-capture joints, but BlazePose's hips, deep inside the body and often under clothes,
    are its least sure landmarks, and the rule's normal is dominated by them: on the PETS train
    persons the rule reads θ 41.0 % top-1 and the shoulder line 50.5 %; blends of the two lie
    between (70 % shoulders: 49.8 %). The shoulders are also what a labeller judges the torso by.
    """
    return shoulder_theta(world)  # in core.orientation, pure numpy: MediaPipe's peer reads θ by it too


class BodyLandmarker:
    def __init__(self, session: ort.InferenceSession) -> None:
        names = {output.name for output in session.get_outputs()}
        missing = {LANDMARKS_OUTPUT, PRESENCE_OUTPUT, WORLD_OUTPUT} - names
        inputs = session.get_inputs()
        if missing or len(inputs) != 1 or list(inputs[0].shape[1:]) != [INPUT_SIZE, INPUT_SIZE, 3]:
            raise ValueError(
                f"not a BlazePose landmark model: inputs {[i.shape for i in inputs]}, outputs {sorted(names)}"
                f" (expected one 1×{INPUT_SIZE}×{INPUT_SIZE}×3 input and {LANDMARKS_OUTPUT}, {PRESENCE_OUTPUT}, {WORLD_OUTPUT})"
            )
        self.session = session
        self.input_name = inputs[0].name

    @classmethod
    def load(cls, path: Path, onnx: OnnxOptions | None = None) -> BodyLandmarker:
        return cls(open_session(path, onnx))

    @staticmethod
    def input_tensor(image: NDArray[np.uint8], region: Region, mirror: bool = False) -> NDArray[np.float32]:
        """The region of ``image`` (RGB) as the model takes it: 1 × 256 × 256 × 3 in [0, 1], zero
        outside the frame; flipped left–right with ``mirror``."""
        cut = cv2.warpAffine(
            image, region.to_input(), (INPUT_SIZE, INPUT_SIZE), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
        if mirror:
            cut = cut[:, ::-1]
        return (cut.astype(np.float32) / 255.0)[None]

    def run(self, image: NDArray[np.uint8], region: Region, mirror: bool = False) -> tuple[BodyLandmarks, NDArray[np.float64]]:
        """The landmarks in ``region``, and the 39 landmarks' frame pixels (the alignment ones
        included). With ``mirror`` the model sees the region flipped left–right, and what it
        reads is flipped back (x, world x and left against right), so that the answer is in the
        frame's own terms either way."""
        raw, presence, world = self.session.run(
            [LANDMARKS_OUTPUT, PRESENCE_OUTPUT, WORLD_OUTPUT], {self.input_name: self.input_tensor(image, region, mirror)}
        )
        points = np.asarray(raw, dtype=np.float64).reshape(-1, 5)
        world_points = np.asarray(world, dtype=np.float64).reshape(-1, 3)
        if mirror:
            points = points[mirror_index(len(points))]
            points[:, 0] = INPUT_SIZE - points[:, 0]
            world_points = world_points[mirror_index(len(world_points))]
            world_points[:, 0] = -world_points[:, 0]
        image_xy = region.to_frame(points[:, :2])
        world_points = world_points[:BODY_LANDMARKS]
        # World landmarks come in the region's axes: turned back by its rotation they are the camera's.
        cos, sin = math.cos(region.rotation), math.sin(region.rotation)
        turned = world_points.copy()
        turned[:, 0] = cos * world_points[:, 0] - sin * world_points[:, 1]
        turned[:, 1] = sin * world_points[:, 0] + cos * world_points[:, 1]
        visibility = sigmoid(points[:BODY_LANDMARKS, 3])
        person = float(np.asarray(presence).reshape(-1)[0])
        theta = torso_theta(turned)
        confidence = person * float(visibility[list(BLAZEPOSE_SHOULDERS)].min()) if theta is not None else 0.0
        found = BodyLandmarks(region, image_xy[:BODY_LANDMARKS], turned, visibility, person, theta, confidence)
        return found, image_xy

    def landmarks(
        self,
        image: NDArray[np.uint8],
        box: NDArray[np.floating] | tuple[float, float, float, float],
        refine: bool = False,
        mirror: bool = False,
    ) -> BodyLandmarks:
        """One person's landmarks from their box; with ``refine``, a second pass on the region the
        first pass's alignment landmarks give, as MediaPipe tracks a person from frame to frame;
        with ``mirror``, θ and its confidence also from a pass on the region flipped (``mirrored_mean``)."""
        found, all_xy = self.run(image, region_from_box(box))
        if refine and found.presence >= 0.5:
            found, _ = self.run(image, region_from_alignment(all_xy[HIP_CENTRE], all_xy[BODY_REACH]))
        if mirror:
            flipped, _ = self.run(image, found.region, mirror=True)
            found = mirrored_mean(found, flipped)
        return found


def mirrored_mean(straight: BodyLandmarks, flipped: BodyLandmarks) -> BodyLandmarks:
    """The mirror test: the model's θ is not symmetric under a left–right flip of its input,
    though the truth is, so the two readings (the flipped one already turned back) are averaged,
    each weighted by its confidence; the confidence is their mean. A reading with no θ gives way
    to the other. Everything but θ and confidence is the straight pass's."""
    readings = [(t, c) for t, c in ((straight.theta_deg, straight.confidence), (flipped.theta_deg, flipped.confidence)) if t is not None]
    if not readings:
        return straight
    weights = np.array([max(c, 1e-6) for _, c in readings])
    angles = np.radians([t for t, _ in readings])
    theta = math.degrees(math.atan2(float(weights @ np.sin(angles)), float(weights @ np.cos(angles)))) % 360.0
    confidence = float(np.mean([c for _, c in readings])) if len(readings) == 2 else 0.5 * readings[0][1]
    return replace(straight, theta_deg=theta, confidence=confidence)
