"""The client and the server agree on the stream's messages, from one definition: the server's
models (``service/facing/service/serving/protocol.py``). The client cannot import them, so it carries their JSON Schema,
``client/facing/client/stream_protocol.schema.json``, which must equal them; whatever the client builds must be
a message the server accepts; and what a real server sends must be a message of the protocol."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from websockets.sync.client import connect

from facing.client.stream import UNCHANGED, config_message, frame_header, stream_protocol_schema
from facing.service.serving.protocol import (
    CLIENT_MESSAGE,
    SERVER_MESSAGE,
    ConfigAck,
    ConfigMessage,
    FrameHeaderMessage,
    StreamError,
    StreamResult,
    protocol_schema,
)
from tests.frames import encode, frame_rgb
from tests.integration.conftest import start_server, stop, wait_ready

SCHEMA_FILE = Path(__file__).resolve().parents[2] / "client" / "facing" / "client" / "stream_protocol.schema.json"
CAMERA = {"fx": 500.0, "fy": 500.0, "cx": 384.0, "cy": 288.0, "height_m": 1.2, "pitch_rad": 0.1}
ROBOT = {"x": 1.0, "y": -2.0, "yaw": 0.5}
# Each keyword of ``configure`` / ``config_message``, with values a client may pass.
CONFIG_KEYWORDS: dict[str, list[Any]] = {
    "budget_ms": [0.5, 80, 60_000.0],
    "detector": ["hog", "haar", "movenet", "centernet", "yolo"],
    "detect_every": ["auto", 1, 100],
    "camera": [CAMERA, None],
    "walking_fusion": [True, False],
    "robot": [ROBOT, {"x": 0, "y": 0, "yaw": 0}, None],
    "map_id": ["home", None],
}


def test_the_clients_copy_of_the_schema_is_the_servers() -> None:
    assert json.loads(SCHEMA_FILE.read_text(encoding="utf-8")) == protocol_schema(), (
        "client/facing/client/stream_protocol.schema.json differs from the server's models: regenerate it with "
        "`python -m facing.service.serving.protocol > client/facing/client/stream_protocol.schema.json`"
    )
    assert stream_protocol_schema() == protocol_schema()  # as the installed package reads it


def test_configure_has_a_keyword_for_each_config_field_and_no_other() -> None:
    assert set(CONFIG_KEYWORDS) == set(ConfigMessage.model_fields) - {"type"}


@pytest.mark.parametrize(("keyword", "value"), [(k, v) for k, values in CONFIG_KEYWORDS.items() for v in values])
def test_every_config_the_client_builds_is_one_the_server_accepts(keyword: str, value: Any) -> None:
    message = CLIENT_MESSAGE.validate_json(config_message(**{keyword: value}))
    assert isinstance(message, ConfigMessage) and message.model_fields_set == {"type", keyword}
    assert message.model_dump(include={keyword}) == {keyword: value}


def test_keywords_left_as_they_are_send_nothing() -> None:
    message = CLIENT_MESSAGE.validate_json(config_message())
    assert isinstance(message, ConfigMessage) and message.model_fields_set == {"type"}
    assert json.loads(config_message(budget_ms=None, camera=UNCHANGED, map_id=None)) == {"type": "config", "map_id": None}
    everything = {k: values[0] for k, values in CONFIG_KEYWORDS.items()}
    assert CLIENT_MESSAGE.validate_json(config_message(**everything)).model_fields_set == {"type", *everything}


@pytest.mark.parametrize(
    ("frame_id", "timestamp", "robot"), [(0, None, None), (None, 12.34, None), (-5, 0, ROBOT), (2**40, -1e10, None), (None, None, ROBOT)]
)
def test_every_frame_header_the_client_builds_is_one_the_server_accepts(
    frame_id: int | None, timestamp: float | None, robot: dict[str, float] | None
) -> None:
    header = frame_header(frame_id, timestamp, robot)
    assert header is not None
    message = CLIENT_MESSAGE.validate_json(header)
    assert isinstance(message, FrameHeaderMessage)
    assert (message.frame_id, message.timestamp) == (frame_id, timestamp)
    assert message.robot is None if robot is None else message.robot.model_dump() == robot
    assert frame_header(None, None, None) is None  # nothing to say: no header, the frame goes alone


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    process, url = start_server([])
    try:
        wait_ready(process, url)
        yield url.replace("http://", "ws://") + "/v1/stream"
    finally:
        stop(process)


@pytest.mark.slow
def test_what_a_real_server_sends_is_a_message_of_the_protocol(server: str) -> None:
    sent: list[str | bytes] = [
        config_message(budget_ms=500, detect_every=2, walking_fusion=False),
        config_message(camera=CAMERA, robot=ROBOT),
        config_message(detect_every="auto", camera=None, robot=None, map_id=None),
        '{"type": "config", "detect_every": 0}',
        config_message(map_id="nowhere"),
        "not json",
        b"garbage, not an image",
        config_message(camera=CAMERA, robot=ROBOT),
    ]
    with connect(server, max_size=None) as ws:
        answers = []
        for message in sent:
            ws.send(message)
            answers.append(ws.recv(timeout=30))
        for i in range(3):
            time.sleep(0.05)  # under the frame-rate limit
            header = frame_header(100 + i, i / 7, ROBOT if i == 1 else None)
            assert header is not None
            ws.send(header)
            ws.send(encode(frame_rgb(100 + i)))
            answers.append(ws.recv(timeout=60))
    messages = [SERVER_MESSAGE.validate_json(answer) for answer in answers]
    kinds = [type(m) for m in messages]
    assert kinds[:3] == [ConfigAck] * 3 and kinds[3:7] == [StreamError] * 4 and kinds[7] is ConfigAck
    assert all(isinstance(m, StreamResult) for m in messages[8:]), answers[8:]
    results = [m for m in messages if isinstance(m, StreamResult)]
    assert [r.frame_id for r in results] == [100, 101, 102] and any(r.persons for r in results)
    # With a camera and the robot's pose, floor positions and goals, as the protocol has them.
    assert any(p.position is not None and p.goal is not None for r in results for p in r.persons)


def test_the_regeneration_command_the_protocol_page_gives_writes_the_copy_the_client_carries(tmp_path: Path) -> None:
    import shlex
    import subprocess
    import sys

    from tests.docs import REPO, example

    command = example("protocol-schema").strip().replace(".venv/bin/python", shlex.quote(sys.executable))
    command = command.replace("client/facing/client/stream_protocol.schema.json", str(tmp_path / "schema.json"))
    subprocess.run(["bash", "-euo", "pipefail", "-c", command], cwd=REPO, check=True, timeout=60)
    assert (tmp_path / "schema.json").read_text() == SCHEMA_FILE.read_text()
