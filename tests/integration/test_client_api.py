"""The Python client against a real server on loopback."""

from __future__ import annotations

import pytest

from client import FacingClient, FacingClientError
from tests.frames import encode, frame_rgb, gt_boxes

pytestmark = pytest.mark.slow


def test_the_client_classifies_a_frame_with_and_without_boxes(server_url: str) -> None:
    jpeg = encode(frame_rgb())
    with FacingClient(server_url) as client:
        assert client.is_ready()
        detected = client.classify_frame(jpeg)
        assert detected.width == 768 and len(detected.persons) > 0
        boxes = gt_boxes()[:2].tolist()
        given = client.classify_frame(jpeg, boxes=boxes)
        assert [list(p.box) for p in given.persons] == [[round(v, 2) for v in b] for b in boxes]
        assert all(0 <= p.orientation.class_index < 8 for p in given.persons)


def test_the_client_reads_files(server_url: str, tmp_path: object) -> None:
    from pathlib import Path

    path = Path(str(tmp_path)) / "frame.png"
    path.write_bytes(encode(frame_rgb(), "PNG"))
    with FacingClient(server_url) as client:
        assert client.classify_frame(path, boxes=[[377, 180, 26, 79]]).persons[0].score is None


def test_refusals_carry_the_servers_code(server_url: str) -> None:
    with FacingClient(server_url) as client, pytest.raises(FacingClientError) as info:
        client.classify_frame(b"\xff\xd8\xffnot really a jpeg")
    assert info.value.status == 400 and info.value.code == "invalid_image"


def test_an_unreachable_server_is_a_clear_error() -> None:
    with FacingClient("http://127.0.0.1:9", timeout_s=2) as client:
        assert not client.is_ready()
        with pytest.raises(FacingClientError, match="cannot reach"):
            client.classify_frame(b"\x89PNG\r\n\x1a\n")
