"""The JSON shapes the HTTP API returns (they are also its OpenAPI schema)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from service.geometry import CameraModel, person_position
from service.movenet import KEYPOINT_NAMES
from service.pipeline import FrameAnalysis, Orientation, Person
from service.plan_schemas import GoalOut, PoseOut


class OrientationOut(BaseModel):
    model_config = ConfigDict(populate_by_name=True)

    class_: int = Field(alias="class", ge=0, le=7, description="orientation class k: θ in [45k − 22.5°, 45k + 22.5°)")
    angle_deg: float = Field(description="the class centre, 45k degrees")
    continuous_deg: float = Field(description="circular mean of the class centres weighted by the probabilities, [0, 360)")
    probabilities: list[float] = Field(
        min_length=8, max_length=8, description="over the 8 classes: the net's softmax, with the keypoint θ weighed in where there is one"
    )
    keypoint_deg: float | None = Field(
        None, description="θ from the shoulders, hips and nose alone (detector 'movenet'); null without them or with keypoint_kappa 0"
    )


class PositionOut(BaseModel):
    frame_id: str = Field("base_link", description="the robot's base frame (REP-103: x forward, y left, z up)")
    x: float = Field(description="metres forward of the camera's foot point")
    y: float = Field(description="metres to the left")
    range_m: float
    facing_yaw: float = Field(description="where the person faces, radians counter-clockwise from +x, in (−π, π]")


class PersonOut(BaseModel):
    box: list[float] = Field(min_length=4, max_length=4, description="[x, y, w, h] in pixels")
    score: float | None = Field(description="detector confidence (HOG: SVM margin; MoveNet, YOLO: 0–1); null for boxes the client gave")
    orientation: OrientationOut
    keypoints: dict[str, list[float]] | None = Field(
        None,
        description="body keypoints by COCO name (nose, left_shoulder, …, right_ankle): [x, y, score] in pixels; detector 'movenet' only",
    )
    position: PositionOut | None = Field(
        None, description="floor position from the box's foot point, when a camera model is known; null above the horizon"
    )
    goal: GoalOut | None = Field(
        None, description="where the robot should stand to see this person's face (map frame), when the robot pose and camera are known"
    )
    second_look: PoseOut | None = Field(
        None, description="where to look at this person again first (as /v1/plan's second_look), when the robot pose and camera are known"
    )


def orientation_out(o: Orientation) -> OrientationOut:
    return OrientationOut(
        class_=o.class_index,
        angle_deg=o.angle_deg,
        continuous_deg=o.continuous_deg,
        probabilities=list(o.probabilities),
        keypoint_deg=o.keypoint_deg,
    )


class CropsOut(BaseModel):
    crops: list[OrientationOut]
    timings_ms: dict[str, float]


class ImageOut(BaseModel):
    width: int
    height: int


class FrameOut(BaseModel):
    persons: list[PersonOut]
    image: ImageOut
    timings_ms: dict[str, float] = Field(description="decode, detect, classify and total, in milliseconds")

    @classmethod
    def from_analysis(cls, analysis: FrameAnalysis, camera: CameraModel | None = None) -> FrameOut:
        def position(p: Person) -> PositionOut | None:
            located = person_position(camera, p.box, p.orientation.continuous_deg) if camera else None
            return PositionOut(**located) if located else None

        return cls(
            persons=[
                PersonOut(
                    box=list(p.box),
                    score=p.score,
                    orientation=orientation_out(p.orientation),
                    keypoints=None if p.keypoints is None else {name: list(k) for name, k in zip(KEYPOINT_NAMES, p.keypoints)},
                    position=position(p),
                )
                for p in analysis.persons
            ],
            image=ImageOut(width=analysis.width, height=analysis.height),
            timings_ms={k: round(v, 3) for k, v in analysis.timings_ms.items()},
        )


class ErrorBody(BaseModel):
    code: str
    message: str


class ErrorOut(BaseModel):
    error: ErrorBody


def error_responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` documenting each of ``codes`` as an ``ErrorOut`` body."""
    return {code: {"model": ErrorOut} for code in codes}


class StatusOut(BaseModel):
    status: str


class ModelOut(BaseModel):
    model_config = ConfigDict(extra="allow")

    path: str
    config: dict[str, Any]
