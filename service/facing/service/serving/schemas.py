"""The JSON shapes the HTTP API returns (they are also its OpenAPI schema)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from facing.core.onnx_sessions import busy_intra_op_threads, intra_op_threads
from facing.core.orientation import angle_to_class
from facing.service.config.settings import Settings
from facing.service.frames.perceiver import Perception, SeenPerson
from facing.service.perception.detectors.movenet import KEYPOINT_NAMES
from facing.service.perception.head import HeadCard
from facing.service.perception.pipeline import Orientation, Source
from facing.service.perception.view import View
from facing.service.serving.plan_schemas import GoalOut, PoseOut
from facing.service.tracking.tracking import TrackedPerson


class OrientationOut(BaseModel):
    model_config = ConfigDict(populate_by_name=True)

    class_: int = Field(
        alias="class",
        ge=0,
        description="orientation class k: θ in [45k − 22.5°, 45k + 22.5°) for the 8 classes of the bundled model (GET /v1/model: config.class_centres_deg)",
    )
    class_centre_deg: float = Field(description="the class centre, 45k degrees")
    continuous_deg: float = Field(description="circular mean of the class centres weighted by the probabilities, [0, 360)")
    probabilities: list[float] = Field(
        min_length=1,
        description="one per class of the served model: the net's softmax, with the keypoints' and landmarks' θ weighed in where there are any, calibrated so that their largest is confidence",
    )
    keypoint_deg: float | None = Field(
        None, description="θ from the shoulders, hips and nose alone (detector 'movenet'); null without them or with keypoint_kappa 0"
    )
    landmark_deg: float | None = Field(
        None, description="θ from the 3D body landmarks alone (landmarks.people > 0, for the tallest people); null where none were read"
    )
    landmark_confidence: float | None = Field(
        None, ge=0, le=1, description="how far landmark_deg can be trusted: the person's presence × the shoulders' visibility"
    )
    sources: list[Source] = Field(
        description="what the probabilities weigh: the net (left out for people taller than it knows where landmarks answer), keypoints, landmarks, and the learned head (pooled in where landmarks were read)"
    )
    confidence: float = Field(
        ge=0,
        le=1,
        description="the probability that class is right, calibrated on real eye-level people (server.confidence_path); the largest of probabilities",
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
        None,
        description="where to look at this person again first (as /v1/plan's second_look), when the robot pose and camera are known "
        "and the orientation's confidence is below planner.second_look_below",
    )


def orientation_out(o: Orientation) -> OrientationOut:
    return OrientationOut(
        class_=o.class_,
        class_centre_deg=o.class_centre_deg,
        continuous_deg=o.continuous_deg,
        probabilities=list(o.probabilities),
        keypoint_deg=o.keypoint_deg,
        landmark_deg=o.landmark_deg,
        landmark_confidence=o.landmark_confidence,
        sources=list(o.sources),
        confidence=o.confidence,
    )


class CropsOut(BaseModel):
    crops: list[OrientationOut]
    timings_ms: dict[str, float]


class ViewOut(BaseModel):
    source: Literal["given", "estimated", "assumed"] = Field(
        description="where the view came from: the camera model given, estimated from the frame's people (landmarks.view_from_people), or eye level assumed"
    )
    elevated: bool = Field(description="whether the frame was read as seen from above (a camera 2.5 m up or higher)")
    camera_height_m: float | None = Field(None, description="the camera's height, given or estimated; null where assumed")
    horizon_y: float | None = Field(None, description="the estimate's horizon, image row in pixels; null unless estimated")
    people: int | None = Field(None, description="how many people (boxes) the estimate came from; null unless estimated")
    frames: int | None = Field(
        None,
        description="how many frames those people were seen in: 1 for a frame alone, more over a stream's last frames; null unless estimated",
    )

    @classmethod
    def of(cls, view: View) -> ViewOut:
        return cls(**asdict(view))


class ImageOut(BaseModel):
    width: int
    height: int
    view: ViewOut = Field(default_factory=lambda: ViewOut(source="assumed", elevated=False), description="how the frame's view was taken")


def person_fields(seen: SeenPerson) -> dict[str, Any]:
    """A ``PersonOut``'s fields, built once, for it and for the stream's ``TrackedPersonOut``."""
    p = seen.person
    return {
        "box": list(p.box),
        "score": p.score,
        "orientation": orientation_out(p.orientation),
        "keypoints": None if p.keypoints is None else {name: list(k) for name, k in zip(KEYPOINT_NAMES, p.keypoints)},
        "position": None if seen.position is None else PositionOut(**asdict(seen.position)),
        "goal": None if seen.goal is None else GoalOut.from_candidate(seen.goal, orientation_confidence=p.orientation.confidence),
        "second_look": None if seen.second_look is None else PoseOut.from_pose(seen.second_look),
    }


def person_out(seen: SeenPerson) -> PersonOut:
    return PersonOut(**person_fields(seen))


def rounded_timings(timings_ms: dict[str, float]) -> dict[str, float]:
    return {k: round(v, 3) for k, v in timings_ms.items()}


class FrameOut(BaseModel):
    persons: list[PersonOut]
    image: ImageOut
    timings_ms: dict[str, float] = Field(description="decode, detect, classify, landmarks (where read) and total, in milliseconds")

    @classmethod
    def from_perception(cls, perception: Perception) -> FrameOut:
        return cls(
            persons=[person_out(seen) for seen in perception.persons],
            image=ImageOut(width=perception.width, height=perception.height, view=ViewOut.of(perception.view)),
            timings_ms=rounded_timings(perception.timings_ms),
        )


class AngleOut(BaseModel):
    """A continuous θ and the class it falls in."""

    model_config = ConfigDict(populate_by_name=True)
    continuous_deg: float = Field(description="θ in [0, 360)")
    class_: int = Field(alias="class", ge=0, le=7, description="the class θ falls in")

    @classmethod
    def of(cls, theta_deg: float) -> AngleOut:
        return cls(continuous_deg=theta_deg, class_=int(angle_to_class(theta_deg)))


class WalkingOut(BaseModel):
    continuous_deg: float = Field(description="θ of the walking direction, [0, 360)")
    speed: float
    speed_unit: Literal["m/s", "heights/s"] = Field(description="m/s on the floor with a camera model, else box heights per second")


class TrackedPersonOut(PersonOut):
    """A person in a stream's answer: as in /v1/frames, plus their track."""

    track_id: int = Field(description="the same person keeps the same id while the track lives")
    smoothed: AngleOut = Field(
        description="the orientation's θ smoothed over the track (an answer of the net alone for someone it is too tall for leaves it as it was while landmarks are on)"
    )
    walking: WalkingOut | None = Field(description="the walking direction, while the person walks")
    fused: AngleOut = Field(description="smoothed θ leaning toward the walking direction by how fast the person walks")
    still_s: float = Field(description="seconds since the person last moved")
    landmarks_age_s: float | None = Field(
        None,
        description="seconds since this track's 3D landmarks were last read (0: this frame); a person not read this frame carries "
        "the track's smoothed and fused θ from that reading; null: never read",
    )

    @classmethod
    def from_stream(cls, seen: SeenPerson, tracked: TrackedPerson) -> TrackedPersonOut:
        walking = (
            None
            if tracked.walking_deg is None
            else WalkingOut(continuous_deg=tracked.walking_deg, speed=tracked.speed, speed_unit=tracked.speed_unit)
        )
        return cls(
            **person_fields(seen),
            track_id=tracked.track_id,
            smoothed=AngleOut.of(tracked.smoothed_deg),
            walking=walking,
            fused=AngleOut.of(tracked.fused_deg),
            still_s=tracked.still_s,
            landmarks_age_s=tracked.landmarks_age_s,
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


class HeadOut(BaseModel):
    """The learned orientation head pooled into the route (landmarks.head), from its ONNX metadata."""

    path: str = Field(description="its ONNX file (landmarks.head_path)")
    variant: str = Field(description="the declared variant it is (docs/variants.md)")
    weight: float = Field(ge=0, le=1, description="its probabilities' weight in the log-linear pool with the route's")
    appearance: bool = Field(description="whether it reads the person's crop besides the landmarks, the net and the box")


class ServingOut(BaseModel):
    """What this server runs, beside the net: the settings a user most needs to see in force."""

    preset: str | None = Field(description="the settings preset in force (--preset, FACING_PRESET), or null for none")
    detector: str = Field(description="the detector for frames and streams that give no boxes (a stream may pick another)")
    detectors: list[str] = Field(description="the detectors a stream's config may pick")
    landmark_people: int = Field(description="how many of a frame's tallest people get 3D landmarks (0: the landmark pass is off)")
    networks: dict[str, str] = Field(
        description="where each network runs: its ONNX Runtime execution provider (cpu, cuda, tensorrt, openvino; server.providers), or opencv"
    )
    onnx_threads: dict[str, int] = Field(
        description=(
            "ONNX Runtime intra-op threads of a network call on the CPU: 'alone' in the process (server.onnx_threads,"
            " 0 made the cores this process may use) and while another call runs, 'busy' (server.onnx_busy_threads)"
        )
    )
    head: HeadOut | None = Field(None, description="the learned orientation head pooled into the route; null where none is")

    @classmethod
    def of(cls, settings: Settings, detectors: Iterable[str], networks: dict[str, str], head: HeadCard | None = None) -> ServingOut:
        path = settings.landmarks.head_path
        return cls(
            preset=settings.preset,
            detector=settings.detectors.default,
            detectors=sorted(detectors),
            landmark_people=settings.landmarks.people,
            networks=networks,
            onnx_threads={"alone": intra_op_threads(settings.server.onnx()), "busy": busy_intra_op_threads(settings.server.onnx())},
            head=None
            if head is None or path is None
            else HeadOut(path=str(path), variant=head.variant, weight=head.weight, appearance=head.appearance),
        )

    def describe(self) -> str:
        """One line for the log."""
        landmarks = f"3D landmarks for the {self.landmark_people} tallest" if self.landmark_people else "no landmark pass"
        if self.head is not None:
            landmarks += f" with the learned head {self.head.variant} (weight {self.head.weight:g})"
        where = ", ".join(f"{name} on {provider}" for name, provider in self.networks.items())
        return (
            f"preset {self.preset or '(none)'}, detector {self.detector} (of {', '.join(self.detectors)}), {landmarks}; {where};"
            f" ONNX Runtime threads a call: {self.onnx_threads['alone']} alone, {self.onnx_threads['busy']} while another runs"
        )


class ModelOut(BaseModel):
    model_config = ConfigDict(extra="allow")

    path: str
    serving: ServingOut
    config: dict[str, Any]
