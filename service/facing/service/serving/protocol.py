"""The messages of the WebSocket stream ``/v1/stream``, typed: what a client may send as text, and
what the server answers. Described for people in ``docs/stream-protocol.md``; published as one
JSON Schema by ``protocol_schema()`` (``python -m facing.service.serving.protocol`` prints it, and the client
package carries a copy, ``client/facing/client/stream_protocol.schema.json``, which the tests keep equal to it).

Client → server: a binary message is a frame; a text message is a ``FrameHeaderMessage`` (the id,
capture time and robot pose of the binary frame that follows it) or a ``ConfigMessage`` (changes
to the stream's settings: only the fields given change). Server → client: a ``ConfigAck`` (the whole
configuration, after each config message), a ``StreamResult`` per processed frame, a
``StreamError`` for whatever was refused. Checks that need the stream's state (which detectors it
has, which maps it stores) are the stream's frames' (``frames.stream.StreamFrames.configure``);
everything else is checked here. The messages are made from the frames' plain answers and back:
``ConfigMessage.change``, ``ConfigAck.of``, ``StreamResult.of``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    TypeAdapter,
    ValidationError,
    ValidatorFunctionWrapHandler,
    WrapValidator,
)
from pydantic.json_schema import SkipJsonSchema
from pydantic_core import PydanticCustomError

from facing.core.errors import FacingError, validation_message
from facing.core.geometry import CameraModel
from facing.service.frames.stream import KEEP, FrameAnswer, StreamChange, StreamConfiguration
from facing.service.perception.detectors.registry import DETECTOR_NAMES
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.schemas import ErrorBody, ImageOut, TrackedPersonOut, ViewOut, rounded_timings

# Capture times are seconds on the client's clock (Unix time is about 1.8e9 now): larger ones are a
# client's mistake, and they lose the precision that a frame's spacing needs.
MAX_TIMESTAMP_S = 1e10
MAX_BUDGET_MS = 60_000.0


def must_be(rule: str, *, null: bool = True) -> WrapValidator:
    """One error saying what a field must be, in place of pydantic's one per branch of its type;
    with ``null=False`` a field that may be left out but not given as null."""

    def check(value: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        if value is None and not null:
            raise PydanticCustomError("invalid_field", "must be {rule}, or left out", {"rule": rule})
        try:
            return handler(value)
        except ValidationError:
            raise PydanticCustomError("invalid_field", "must be {rule}", {"rule": rule}) from None

    return WrapValidator(check)


DetectEvery = Literal["auto"] | Annotated[StrictInt, Field(ge=1, le=100)]
DETECT_EVERY_RULE = "'auto' or an integer from 1 to 100"
Budget = Annotated[StrictFloat, Field(gt=0, le=MAX_BUDGET_MS, allow_inf_nan=False)]
BUDGET_RULE = f"a number of milliseconds in (0, {MAX_BUDGET_MS:g}]"


def _absent_is_unchanged(schema: dict[str, Any]) -> None:
    """A config field left out keeps its value: the schema shows no defaults (null is a value)."""
    for field_schema in schema.get("properties", {}).values():
        field_schema.pop("default", None)


# Client → server


class FrameHeaderMessage(BaseModel):
    """Describes the binary frame that follows it; a header that fails its checks is refused and
    leaves any earlier header waiting."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["frame"]
    frame_id: Annotated[StrictInt | None, must_be("an integer")] = Field(
        None, description="the frame's id in the answers; without it, the number of binary messages before this frame"
    )
    timestamp: Annotated[
        Annotated[StrictFloat, Field(ge=-MAX_TIMESTAMP_S, le=MAX_TIMESTAMP_S, allow_inf_nan=False)] | None,
        must_be(f"a number of seconds within ±{MAX_TIMESTAMP_S:g}"),
    ] = Field(None, description="capture time in seconds on the client's clock; without it, when the frame arrived")
    robot: RobotPoseIn | None = Field(None, description="the robot's pose in the map frame when the frame was taken; else the config's")


class ConfigMessage(BaseModel):
    """Changes the stream's settings: the fields given change, the others stay. The server answers
    with a ``ConfigAck``, or a ``StreamError`` and no change at all."""

    model_config = ConfigDict(extra="forbid", json_schema_extra=_absent_is_unchanged)

    type: Literal["config"]
    budget_ms: Annotated[Budget | SkipJsonSchema[None], must_be(BUDGET_RULE, null=False)] = Field(
        None, description="the latency budget answers are judged against (`late`), and strips sized by"
    )
    detector: Annotated[StrictStr | SkipJsonSchema[None], must_be("a detector's name", null=False)] = Field(
        None,
        description=f"one of the server's detectors ({', '.join(DETECTOR_NAMES)}) that it can build: GET /v1/model lists them",
        json_schema_extra={"enum": list(DETECTOR_NAMES)},
    )
    detect_every: Annotated[DetectEvery | SkipJsonSchema[None], must_be(DETECT_EVERY_RULE, null=False)] = Field(
        None,
        description="N: detect on the whole of every N-th frame, classify the tracks' predicted boxes in between; "
        "'auto': detect on every frame, in strips when a whole frame costs more than half the budget",
    )
    camera: CameraModel | None = Field(None, description="the camera model for floor positions and walking speeds in m/s; null: none")
    walking_fusion: Annotated[StrictBool | SkipJsonSchema[None], must_be("true or false", null=False)] = Field(
        None, description="whether `fused` leans toward the walking direction"
    )
    robot: RobotPoseIn | None = Field(None, description="the robot's pose in the map frame, for frames without one; null: none")
    map_id: Annotated[StrictStr | None, must_be("a stored map's id, or null")] = Field(
        None, description="a map stored with PUT /v1/maps/{id}, for the goals; null: open floor"
    )

    def change(self) -> StreamChange:
        """What this message changes: the fields given (``camera``, ``robot`` and ``map_id`` may be
        given as null, so the fields set tell, not their values)."""
        given = self.model_fields_set
        return StreamChange(
            budget_ms=KEEP if self.budget_ms is None else self.budget_ms,
            detector=KEEP if self.detector is None else self.detector,
            detect_every=KEEP if self.detect_every is None else None if self.detect_every == "auto" else self.detect_every,
            camera=self.camera if "camera" in given else KEEP,
            walking_fusion=KEEP if self.walking_fusion is None else self.walking_fusion,
            robot=(None if self.robot is None else self.robot.pose()) if "robot" in given else KEEP,
            map_id=self.map_id if "map_id" in given else KEEP,
        )


ClientMessage = Annotated[FrameHeaderMessage | ConfigMessage, Field(discriminator="type")]
CLIENT_MESSAGE: TypeAdapter[ClientMessage] = TypeAdapter(ClientMessage)


class InvalidMessage(FacingError):
    """A text message that is none of the client's messages: answered with an error, and the stream goes on."""

    code = "invalid_control"


# Errors about the message as a whole, worded for the stream; the rest are pydantic's, by field.
_WHOLE_MESSAGE: dict[str, Callable[[Mapping[str, Any]], str]] = {
    "json_invalid": lambda ctx: f"must be a JSON object, and is not JSON: {ctx.get('error')}",
    "dict_type": lambda ctx: "must be a JSON object",
    "union_tag_not_found": lambda ctx: "needs a type: 'frame' or 'config'",
    "union_tag_invalid": lambda ctx: f"unknown message type {ctx.get('tag')!r}: use 'frame' or 'config'",
}


def parse_client_message(text: str | bytes) -> ClientMessage:
    """A client's text message, checked; ``InvalidMessage`` saying what is wrong with it, else."""
    try:
        return CLIENT_MESSAGE.validate_json(text)
    except ValidationError as exc:
        problems = [
            {**p, "msg": _WHOLE_MESSAGE[p["type"]](p.get("ctx", {}))} if p["type"] in _WHOLE_MESSAGE else p
            for p in exc.errors(include_url=False, include_input=False)
        ]
        raise InvalidMessage(validation_message(problems, "text message")) from None


# Server → client


class ConfigAck(BaseModel):
    """The stream's whole configuration, the answer to every valid config message."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["config"] = "config"
    budget_ms: float
    detector: str
    detect_every: DetectEvery
    camera: CameraModel | None
    walking_fusion: bool
    robot: RobotPoseIn | None
    map_id: str | None

    @classmethod
    def of(cls, config: StreamConfiguration) -> ConfigAck:
        return cls(
            budget_ms=config.budget_ms,
            detector=config.detector,
            detect_every=config.detect_every or "auto",
            camera=config.camera,
            walking_fusion=config.walking_fusion,
            robot=RobotPoseIn.of(config.robot),
            map_id=config.map_id,
        )


class StreamError(BaseModel):
    """Something refused: a control message (``frame_id`` null) or a frame (its id); the stream goes on."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["error"] = "error"
    frame_id: int | None = Field(description="the refused frame's id; null for a control message or a failure outside a frame")
    error: ErrorBody

    @classmethod
    def of(cls, code: str, message: str, frame_id: int | None = None) -> StreamError:
        return cls(frame_id=frame_id, error=ErrorBody(code=code, message=message))


class StreamResult(BaseModel):
    """The answer to one processed frame."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["result"] = "result"
    frame_id: int
    capture_timestamp: float | None = Field(description="the header's timestamp; null without one")
    detected: bool = Field(description="whether the detector ran on this frame (else the tracks' predicted boxes were classified)")
    detection: str = Field(pattern=r"^(full|none|strip [0-9]+/[0-9]+)$", description="'full', 'strip k/n' or 'none'")
    persons: list[TrackedPersonOut]
    image: ImageOut
    timings_ms: dict[str, float] = Field(description="decode, detect, classify, landmarks (where read) and total, in milliseconds")
    age_ms: float = Field(description="from the frame's arrival to this answer")
    late: bool = Field(description="age_ms above budget_ms")
    budget_ms: float
    received: int = Field(description="binary messages received on this stream")
    processed: int = Field(description="frames answered with a result")
    dropped: int = Field(description="frames not processed: replaced by a newer one while waiting, or rate-limited")
    rate_limited: int = Field(description="frames refused for coming faster than the server's stream.max_fps")

    @classmethod
    def of(cls, answer: FrameAnswer, frame_id: int, capture_timestamp: float | None, age_ms: float, counts: StreamCounts) -> StreamResult:
        """The frames' answer with the stream's counters, as it is sent."""
        budget_ms = answer.plan.budget_ms
        return cls(
            frame_id=frame_id,
            capture_timestamp=capture_timestamp,
            detected=answer.plan.detected,
            detection=answer.plan.label,
            persons=[TrackedPersonOut.from_stream(p.seen, p.track) for p in answer.persons],
            image=ImageOut(width=answer.width, height=answer.height, view=ViewOut.of(answer.view)),
            timings_ms=rounded_timings(answer.timings_ms),
            age_ms=round(age_ms, 2),
            late=age_ms > budget_ms,
            budget_ms=budget_ms,
            received=counts.received,
            processed=counts.processed,
            dropped=counts.dropped,
            rate_limited=counts.rate_limited,
        )


@dataclass
class StreamCounts:
    """A stream's counters, as each answer reports them."""

    received: int = 0  # binary messages
    processed: int = 0
    dropped: int = 0  # replaced while waiting, or rate-limited
    rate_limited: int = 0


ServerMessage = Annotated[ConfigAck | StreamError | StreamResult, Field(discriminator="type")]
SERVER_MESSAGE: TypeAdapter[ServerMessage] = TypeAdapter(ServerMessage)


def protocol_schema() -> dict[str, Any]:
    """One JSON Schema document for the stream: ``$defs`` holds ``ClientMessage`` (what a client
    sends as text) and ``ServerMessage`` (what the server answers) with the models they use."""
    unions, definitions = TypeAdapter.json_schemas(
        [("ClientMessage", "validation", CLIENT_MESSAGE), ("ServerMessage", "serialization", SERVER_MESSAGE)]
    )
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Facing /v1/stream messages",
        "description": "The JSON text messages of the WebSocket stream /v1/stream (docs/stream-protocol.md). "
        "Binary messages are frames: JPEG or PNG.",
        "anyOf": [{"$ref": "#/$defs/ClientMessage"}, {"$ref": "#/$defs/ServerMessage"}],
        "$defs": {
            **definitions.get("$defs", {}),
            "ClientMessage": unions[("ClientMessage", "validation")],
            "ServerMessage": unions[("ServerMessage", "serialization")],
        },
    }


def schema_text() -> str:
    """The schema as the client package's copy holds it."""
    return json.dumps(protocol_schema(), indent=2, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    print(schema_text(), end="")
