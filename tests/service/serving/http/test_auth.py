"""The key's places (a header or a subprotocol, never the URL), the WebSocket's Origin check, and the
redaction of a key that a client still puts in a URL, from every log line."""

from __future__ import annotations

import io
import json
import logging

import pytest
from uvicorn.logging import AccessFormatter

from facing.service.serving.http.middleware import key_protocol, origin_allowed, protocol_key
from facing.service.serving.logs import JsonFormatter, RedactKeys


@pytest.mark.parametrize("key", ["s3cret", "with space, comma/slash=", "ключ", "a" * 200])
def test_any_key_goes_as_a_subprotocol_token_and_back(key: str) -> None:
    protocol = key_protocol(key)
    # An HTTP token (RFC 9110): what a browser accepts in new WebSocket(url, protocols).
    assert all(c.isascii() and (c.isalnum() or c in "!#$%&'*+-.^_`|~") for c in protocol)
    assert protocol_key(["facing.v1", protocol]) == key


def test_a_subprotocol_that_is_no_key_gives_none() -> None:
    assert protocol_key(["facing.v1"]) is None
    assert protocol_key(["bearer.%%%"]) is None
    assert protocol_key(["bearer.gA"]) is None  # base64 of a byte that is not UTF-8


@pytest.mark.parametrize(
    ("origin", "host", "allowed", "expected"),
    [
        (None, "127.0.0.1:8000", [], True),  # no Origin: not a browser
        ("http://127.0.0.1:8000", "127.0.0.1:8000", [], True),  # the server's own page
        ("https://robot.local", "robot.local", [], True),  # behind a TLS proxy: default ports on both sides
        ("https://robot.local:443", "robot.local", [], True),
        ("http://robot.local", "robot.local:80", [], True),
        ("https://robot.local", "robot.local:80", [], False),  # 443 is not 80
        ("http://127.0.0.1:8001", "127.0.0.1:8000", [], False),  # another port is another origin
        ("http://localhost:8000", "127.0.0.1:8000", [], False),  # and another name
        ("http://evil.example", "127.0.0.1:8000", [], False),
        ("http://evil.example", None, [], False),
        ("null", "127.0.0.1:8000", [], False),  # a sandboxed frame or a file: page
        ("chrome-extension://abc", "abc", [], False),  # no port to compare
        ("http://evil.example:x", "127.0.0.1:8000", [], False),
        ("http://dash.example", "127.0.0.1:8000", ["http://dash.example"], True),
        ("http://dash.example", "127.0.0.1:8000", ["http://dash.example/"], True),
        ("http://evil.example", "127.0.0.1:8000", ["http://dash.example"], False),
        ("http://127.0.0.1:8000", "127.0.0.1:8000", ["http://dash.example"], True),  # same-origin is never CORS's business
        ("http://anything.example", "127.0.0.1:8000", ["*"], True),
    ],
)
def test_the_origins_a_websocket_may_come_from(origin: str | None, host: str | None, allowed: list[str], expected: bool) -> None:
    assert origin_allowed(origin, host, allowed) is expected


def logged(formatter: logging.Formatter, name: str, msg: str, *args: object, **extra: object) -> str:
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    handler.setFormatter(formatter)
    handler.addFilter(RedactKeys())
    logger = logging.getLogger(f"test.redact.{name}")
    logger.handlers[:], logger.propagate = [handler], False
    logger.setLevel(logging.INFO)
    logger.info(msg, *args, extra=extra)
    return stream.getvalue()


def test_uvicorns_websocket_line_is_redacted() -> None:
    line = logged(
        logging.Formatter("%(message)s"), "ws", '%s - "WebSocket %s" [accepted]', "127.0.0.1:5", "/v1/stream?access_token=s3cret&x=1"
    )
    assert "s3cret" not in line and "access_token=[redacted]&x=1" in line


def test_uvicorns_access_line_is_redacted_and_its_formatter_still_reads_its_arguments() -> None:
    args = ("127.0.0.1:5", "GET", "/v1/model?ACCESS_TOKEN=s3cret", "1.1", 401)
    line = logged(AccessFormatter('%(client_addr)s - "%(request_line)s" %(status_code)s'), "access", '%s - "%s %s HTTP/%s" %d', *args)
    assert line.strip() == '127.0.0.1:5 - "GET /v1/model?ACCESS_TOKEN=[redacted] HTTP/1.1" 401 Unauthorized'


def test_a_field_and_an_argument_that_is_no_string_are_redacted() -> None:
    class Url:
        def __str__(self) -> str:
            return "ws://h/v1/stream?access_token%3Ds3cret"

    line = logged(JsonFormatter(), "json", "opened %s", Url(), url="/v1/stream?access_token=s3cret")
    entry = json.loads(line)
    assert "s3cret" not in line and entry["url"] == "/v1/stream?access_token=[redacted]"
    assert entry["message"] == "opened ws://h/v1/stream?access_token%3D[redacted]"
