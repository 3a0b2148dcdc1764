"""What the server answers, as typed, immutable results (parsed from its JSON)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any


@dataclass(frozen=True)
class Orientation:
    class_: int  # the class k, centred on 45k degrees (θ of orientation.md; the JSON's "class")
    class_centre_deg: float
    continuous_deg: float
    probabilities: tuple[float, ...]
    keypoint_deg: float | None = None  # θ from the 2D keypoints alone, where they were weighed in
    landmark_deg: float | None = None  # θ from the 3D body landmarks alone (landmark_people > 0)
    landmark_confidence: float | None = None
    sources: tuple[str, ...] = ("net",)  # what the probabilities weigh: "net", "keypoints", "landmarks", "head"
    confidence: float | None = None  # the probability that class_ is right, calibrated; the largest of probabilities

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Orientation:
        def optional(key: str) -> float | None:
            value = data.get(key)  # a server from before the landmarks sends no such key
            return None if value is None else float(value)

        return cls(
            int(data["class"]),
            float(data["class_centre_deg"]),
            float(data["continuous_deg"]),
            tuple(float(p) for p in data["probabilities"]),
            optional("keypoint_deg"),
            optional("landmark_deg"),
            optional("landmark_confidence"),
            tuple(str(s) for s in data.get("sources", ("net",))),
            optional("confidence"),  # a server from before issue 38 sends none
        )


@dataclass(frozen=True)
class Position:
    """On the floor in the robot's base frame (REP-103: x forward, y left), metres and radians."""

    x: float
    y: float
    range_m: float
    facing_yaw: float


@dataclass(frozen=True)
class Pose:
    """A pose in the map frame, as a Nav2 goal takes it."""

    frame_id: str
    x: float
    y: float
    yaw: float
    quaternion: tuple[float, float, float, float]  # x, y, z, w

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Pose:
        q = data["quaternion"]
        return cls(data["frame_id"], float(data["x"]), float(data["y"]), float(data["yaw"]), (q["x"], q["y"], q["z"], q["w"]))

    def as_robot(self) -> dict[str, float]:
        """The pose as a request's ``robot``."""
        return {"x": self.x, "y": self.y, "yaw": self.yaw}


@dataclass(frozen=True)
class Goal(Pose):
    """Where the robot should stand to see the face, in the map frame; as a Nav2 goal takes it."""

    score: float
    observed_class: int

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Goal:
        pose = Pose.from_json(data)
        return cls(pose.frame_id, pose.x, pose.y, pose.yaw, pose.quaternion, float(data["score"]), int(data["observed_class"]))


@dataclass(frozen=True)
class Person:
    box: tuple[float, float, float, float]  # x, y, w, h in pixels
    score: float | None
    orientation: Orientation
    position: Position | None = None
    goal: Goal | None = None
    second_look: Pose | None = None  # where to look at the person again from first (with a robot pose)
    keypoints: dict[str, tuple[float, float, float]] | None = None  # by COCO name: x, y pixels and score; detector 'movenet'
    # On a stream only:
    track_id: int | None = None
    smoothed_deg: float | None = None  # over the track
    fused_deg: float | None = None  # smoothed, leaning toward the walking direction
    walking_deg: float | None = None
    still_s: float | None = None
    landmarks_age_s: float | None = None  # since the track's landmarks were last read (0: this frame); None: never

    @classmethod
    def from_json(cls, p: dict[str, Any]) -> Person:
        box = p["box"]
        position = p.get("position")
        return cls(
            box=(float(box[0]), float(box[1]), float(box[2]), float(box[3])),
            score=p["score"],
            orientation=Orientation.from_json(p["orientation"]),
            position=None if position is None else Position(position["x"], position["y"], position["range_m"], position["facing_yaw"]),
            goal=None if p.get("goal") is None else Goal.from_json(p["goal"]),
            second_look=None if p.get("second_look") is None else Pose.from_json(p["second_look"]),
            keypoints=None
            if p.get("keypoints") is None
            else {name: (float(k[0]), float(k[1]), float(k[2])) for name, k in p["keypoints"].items()},
            track_id=p.get("track_id"),
            smoothed_deg=(p.get("smoothed") or {}).get("continuous_deg"),
            fused_deg=(p.get("fused") or {}).get("continuous_deg"),
            walking_deg=(p.get("walking") or {}).get("continuous_deg"),
            still_s=p.get("still_s"),
            landmarks_age_s=p.get("landmarks_age_s"),
        )

    def sighting(self, robot: dict[str, float]) -> dict[str, Any]:
        """This look at the person as one of ``/v1/plan``'s ``sightings``, for a robot at ``robot``
        (x, y, yaw in the map frame) when the frame was taken; needs the frame's ``position``
        (send ``camera`` with it)."""
        if self.position is None:
            raise ValueError("the person has no position: send the camera model with the frame")
        c, s = math.cos(robot["yaw"]), math.sin(robot["yaw"])
        x = robot["x"] + c * self.position.x - s * self.position.y
        y = robot["y"] + s * self.position.x + c * self.position.y
        return {"robot": dict(robot), "x": x, "y": y, "probabilities": list(self.orientation.probabilities)}

    @property
    def best_deg(self) -> float:
        """The fused orientation on a stream, else the single-frame continuous angle."""
        return self.fused_deg if self.fused_deg is not None else self.orientation.continuous_deg


@dataclass(frozen=True)
class View:
    """How the server took the frame's view: the camera model given, estimated from the people (over
    a stream's last frames), or eye level assumed; read from above where ``elevated``."""

    source: str = "assumed"  # "given", "estimated" or "assumed"
    elevated: bool = False
    camera_height_m: float | None = None
    horizon_y: float | None = None  # image row, pixels, where estimated
    people: int | None = None
    frames: int | None = None

    @classmethod
    def from_json(cls, data: dict[str, Any] | None) -> View:
        if data is None:  # a server from before issue 38 sends none
            return cls()
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclass(frozen=True)
class FrameResult:
    persons: tuple[Person, ...]
    width: int
    height: int
    timings_ms: dict[str, float]
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)  # the server's JSON, as it came
    view: View = View()

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FrameResult:
        persons = tuple(Person.from_json(p) for p in data["persons"])
        image = data["image"]
        return cls(persons, image["width"], image["height"], dict(data["timings_ms"]), data, View.from_json(image.get("view")))


@dataclass(frozen=True)
class StreamResult(FrameResult):
    frame_id: int = 0
    age_ms: float = 0.0  # from the server's receipt of the frame to its answer
    dropped: int = 0  # frames this stream has dropped so far (latest frame wins)
    detected: bool = True  # whether the detector ran on this frame

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> StreamResult:
        frame = FrameResult.from_json(data)
        return cls(
            frame.persons,
            frame.width,
            frame.height,
            frame.timings_ms,
            data,
            frame.view,
            int(data["frame_id"]),
            float(data["age_ms"]),
            int(data["dropped"]),
            bool(data.get("detected", True)),
        )


@dataclass(frozen=True)
class PlanResult:
    goal: Goal | None  # None when no candidate is reachable with a view of the person
    reason: str | None
    facing_yaw: float
    candidates: tuple[dict[str, Any], ...]
    second_look: Pose | None = None  # where to look at the person again from before driving to the goal
    person: dict[str, float] | None = None  # x, y and facing_yaw the plan used (sightings fused)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PlanResult:
        goal, look = data.get("goal"), data.get("second_look")
        return cls(
            None if goal is None else Goal.from_json(goal),
            data.get("reason"),
            float(data["facing_yaw"]),
            tuple(data["candidates"]),
            None if look is None else Pose.from_json(look),
            data.get("person"),
        )
