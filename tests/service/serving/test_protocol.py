"""The stream's messages (``service/facing/service/serving/protocol.py``): what they accept and refuse, what they send, and
that docs/stream-protocol.md describes them as they are."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, TypeAdapter, ValidationError

from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.protocol import (
    CLIENT_MESSAGE,
    MAX_BUDGET_MS,
    MAX_TIMESTAMP_S,
    SERVER_MESSAGE,
    ConfigAck,
    ConfigMessage,
    FrameHeaderMessage,
    InvalidMessage,
    StreamError,
    StreamResult,
    parse_client_message,
    protocol_schema,
)
from facing.service.serving.schemas import ErrorBody
from tests.strategies import JSON_VALUES, STREAM_CONTROL

DOC = Path(__file__).resolve().parents[3] / "docs" / "stream-protocol.md"
CAMERA = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0, "height_m": 1.2, "pitch_rad": 0.1}


def parse(message: dict[str, Any]) -> FrameHeaderMessage | ConfigMessage:
    return parse_client_message(json.dumps(message))


def refusal(text: str) -> str:
    with pytest.raises(InvalidMessage) as refused:
        parse_client_message(text)
    assert refused.value.code == "invalid_control"
    return str(refused.value)


def test_a_frame_header_gives_id_time_and_pose() -> None:
    header = parse({"type": "frame", "frame_id": 17, "timestamp": 12, "robot": {"x": 1.0, "y": -2.0, "yaw": 0.5}})
    assert isinstance(header, FrameHeaderMessage)
    assert header.frame_id == 17 and header.timestamp == 12.0 and isinstance(header.timestamp, float)
    assert header.robot is not None and (header.robot.x, header.robot.y, header.robot.yaw) == (1.0, -2.0, 0.5)
    bare = parse({"type": "frame", "frame_id": None})
    assert isinstance(bare, FrameHeaderMessage) and bare.frame_id is None and bare.timestamp is None and bare.robot is None


def test_a_config_tells_a_field_left_out_from_one_set_to_null() -> None:
    cleared = parse({"type": "config", "camera": None, "robot": None})
    assert isinstance(cleared, ConfigMessage) and cleared.model_fields_set == {"type", "camera", "robot"}
    untouched = parse({"type": "config", "budget_ms": 80})
    assert isinstance(untouched, ConfigMessage) and untouched.model_fields_set == {"type", "budget_ms"}
    assert untouched.budget_ms == 80.0 and untouched.camera is None and untouched.detector is None
    full = parse(
        {
            "type": "config",
            "budget_ms": 120.5,
            "detector": "haar",
            "detect_every": "auto",
            "camera": CAMERA,
            "walking_fusion": False,
            "robot": {"x": 0, "y": 0},
            "map_id": "home",
        }
    )
    assert isinstance(full, ConfigMessage) and full.camera is not None and full.camera.fx == 500.0
    assert full.detect_every == "auto" and full.walking_fusion is False and full.map_id == "home"
    assert parse({"type": "config", "detect_every": 100}).detect_every == 100  # type: ignore[union-attr]


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("not json", "must be a JSON object"),
        ("[1, 2]", "must be a JSON object"),
        ("{}", "needs a type"),
        ('{"type": "dance"}', "unknown message type 'dance'"),
        ('{"type": 3}', "unknown message type"),
        ('{"type": "frame", "frame_id": "x"}', "frame_id: must be an integer"),
        ('{"type": "frame", "frame_id": true}', "frame_id: must be an integer"),
        ('{"type": "frame", "frame_id": 1.0}', "frame_id: must be an integer"),
        ('{"type": "frame", "timestamp": true}', "timestamp: must be a number of seconds within ±1e+10"),
        ('{"type": "frame", "timestamp": NaN}', "timestamp"),
        ('{"type": "frame", "timestamp": Infinity}', "timestamp"),
        ('{"type": "frame", "timestamp": 1e11}', "timestamp"),
        ('{"type": "frame", "timestamp": 1' + "0" * 400 + "}", "timestamp"),
        ('{"type": "frame", "robot": {"x": 1.0}}', "frame.robot.y"),
        ('{"type": "frame", "fps": 30}', "frame.fps"),
        ('{"type": "config", "detect_every": 0}', "detect_every: must be 'auto' or an integer from 1 to 100"),
        ('{"type": "config", "detect_every": 101}', "detect_every"),
        ('{"type": "config", "detect_every": true}', "detect_every"),
        ('{"type": "config", "detect_every": "often"}', "detect_every"),
        ('{"type": "config", "detect_every": null}', "detect_every: must be 'auto' or an integer from 1 to 100, or left out"),
        ('{"type": "config", "budget_ms": 0}', "budget_ms: must be a number of milliseconds in (0, 60000]"),
        ('{"type": "config", "budget_ms": 60001}', "budget_ms"),
        ('{"type": "config", "budget_ms": true}', "budget_ms"),
        ('{"type": "config", "budget_ms": NaN}', "budget_ms"),
        ('{"type": "config", "detector": 3}', "detector"),
        ('{"type": "config", "detector": null}', "detector"),
        ('{"type": "config", "walking_fusion": "yes"}', "walking_fusion: must be true or false"),
        ('{"type": "config", "walking_fusion": 1}', "walking_fusion"),
        ('{"type": "config", "camera": {"fx": -1}}', "config.camera.fx"),
        ('{"type": "config", "robot": {"x": "left"}}', "config.robot.x"),
        ('{"type": "config", "map_id": 3}', "map_id"),
        ('{"type": "config", "budget": 80}', "config.budget"),  # a typo is refused, not ignored
    ],
)
def test_what_is_refused_says_what_is_wrong(text: str, words: str) -> None:
    assert words in refusal(text)


@settings(deadline=None)  # the machine is shared: a slow example is no failure
@given(STREAM_CONTROL)
def test_any_control_message_parses_or_is_refused_as_invalid_control(control: dict[str, Any]) -> None:
    try:
        message = parse(control)
    except InvalidMessage as exc:
        assert str(exc)
        return
    assert message.type == control["type"] and message.model_fields_set == set(control)


@settings(deadline=None)
@given(
    st.fixed_dictionaries(
        {"type": st.just("frame")},
        optional={
            "frame_id": st.integers() | JSON_VALUES,
            "timestamp": st.floats() | st.integers() | JSON_VALUES,
            "robot": st.just({"x": 1.0, "y": -2.0, "yaw": 0.5}) | st.just({"x": 1}) | JSON_VALUES,
        },
    )
)
def test_a_frame_header_is_accepted_exactly_where_the_stream_accepted_it_before(header: dict[str, Any]) -> None:
    """The checks ``StreamSession.handle_control`` made by hand, before this module."""
    frame_id, timestamp, robot = header.get("frame_id"), header.get("timestamp"), header.get("robot")
    try:
        robot_valid = robot is None or RobotPoseIn.model_validate(robot) is not None
    except ValidationError:
        robot_valid = False
    valid = (
        (frame_id is None or (isinstance(frame_id, int) and not isinstance(frame_id, bool)))
        and (
            timestamp is None
            or (isinstance(timestamp, int | float) and not isinstance(timestamp, bool) and abs(timestamp) <= MAX_TIMESTAMP_S)
        )
        and robot_valid
    )
    try:
        parse(header)
    except InvalidMessage:
        assert not valid
    else:
        assert valid


def test_the_answers_keep_their_json_shape() -> None:
    ack = ConfigAck(budget_ms=80, detector="hog", detect_every="auto", camera=None, walking_fusion=True, robot=None, map_id=None)
    assert json.loads(ack.model_dump_json(by_alias=True)) == {
        "type": "config",
        "budget_ms": 80.0,
        "detector": "hog",
        "detect_every": "auto",
        "camera": None,
        "walking_fusion": True,
        "robot": None,
        "map_id": None,
    }
    error = StreamError(frame_id=None, error=ErrorBody(code="invalid_control", message="no"))
    assert json.loads(error.model_dump_json()) == {"type": "error", "frame_id": None, "error": {"code": "invalid_control", "message": "no"}}
    example = next(e for e in doc_examples("Server → client") if e["type"] == "result")
    result = SERVER_MESSAGE.validate_json(json.dumps(example))
    assert isinstance(result, StreamResult)
    dumped = json.loads(result.model_dump_json(by_alias=True))
    assert dumped == example  # persons carry "class", as the server sends them
    assert dumped["persons"][0]["orientation"]["class"] == 2


def test_an_answer_with_a_field_the_protocol_lacks_fails_to_validate() -> None:
    with pytest.raises(ValueError, match="extra"):
        SERVER_MESSAGE.validate_python({"type": "error", "frame_id": 1, "error": {"code": "x", "message": "y"}, "retry": True})


def test_the_schema_holds_both_unions_and_is_json_schema() -> None:
    schema = protocol_schema()
    defs = schema["$defs"]
    assert set(defs["ClientMessage"]["discriminator"]["mapping"]) == {"frame", "config"}
    assert set(defs["ServerMessage"]["discriminator"]["mapping"]) == {"config", "error", "result"}
    assert "class" in defs["AngleOut"]["properties"]
    assert not any("default" in field for field in defs["ConfigMessage"]["properties"].values())  # left out is unchanged
    assert json.loads(json.dumps(schema, allow_nan=False)) == schema
    jsonschema.Draft202012Validator.check_schema(schema)


# docs/stream-protocol.md


def doc_section(title: str) -> str:
    text = DOC.read_text(encoding="utf-8")
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end >= 0 else len(text)]


def doc_examples(title: str) -> list[Any]:
    return [json.loads(block) for block in re.findall(r"```json\n(.*?)```", doc_section(title), re.S)]


@pytest.mark.parametrize(
    ("title", "adapter", "models"),
    [
        ("Client → server", CLIENT_MESSAGE, {FrameHeaderMessage, ConfigMessage}),
        ("Server → client", SERVER_MESSAGE, {ConfigAck, StreamError, StreamResult}),
    ],
)
def test_the_docs_examples_are_messages_and_show_every_field(title: str, adapter: TypeAdapter[Any], models: set[type[BaseModel]]) -> None:
    examples = [adapter.validate_json(json.dumps(example, allow_nan=False)) for example in doc_examples(title)]
    assert {type(example) for example in examples} == models  # one example of each message, at least
    section = doc_section(title)
    for model in models:
        for name, field in model.model_fields.items():
            assert f"`{field.alias or name}`" in section, f"docs/stream-protocol.md does not describe {model.__name__}.{name}"


def test_the_docs_state_the_limits_the_models_enforce() -> None:
    section = doc_section("Client → server")
    assert MAX_TIMESTAMP_S == 1e10 and "±1e10" in section
    assert MAX_BUDGET_MS == 60_000 and "(0, 60000]" in section and "from 1 to 100" in section
