"""The WebSocket video stream, sync and async: send frames, read one result per processed frame.

The server keeps only the latest unprocessed frame, so a sender may go as fast as its camera;
results come back for the frames that were processed (``dropped`` counts the rest).

The messages are the server's (``docs/stream-protocol.md``); ``stream_protocol.schema.json``, beside
this module, is their JSON Schema, generated from the server's models and tested against them.
"""

from __future__ import annotations

import enum
import json
import queue
import threading
from collections.abc import AsyncIterator, Iterator
from contextlib import ExitStack
from importlib import resources
from typing import Any, Literal

from websockets.asyncio.client import ClientConnection as AsyncConnection
from websockets.asyncio.client import connect as async_connect
from websockets.exceptions import ConnectionClosed, ConnectionClosedOK, InvalidStatus, InvalidURI
from websockets.sync.client import ClientConnection, connect

from facing.client.rest import FacingClientError, auth_headers
from facing.client.results import StreamResult

# What the server means by each close code it sends (docs/stream-protocol.md).
CLOSE_MEANINGS = {
    1008: "the server needs an API key",
    1009: "a message was over the server's size limit, max_request_bytes",
    1011: "the server failed and logged why",
    1012: "the server is restarting",
    1013: "the server streams as many clients as it may, max_streams: try again later",
}


class StreamClosed(FacingClientError):
    """The server ended the stream: ``close_code`` and ``reason`` as it sent them, or None and ''
    where the connection was lost before a close frame came (as when the server refuses a message
    over its size limit while the client is still sending it, and TCP resets the socket)."""

    def __init__(self, close_code: int | None, reason: str) -> None:
        self.close_code = close_code
        self.reason = reason
        if close_code is None:
            text = "the stream's connection was lost without a close frame (a message over the server's size limit is one cause)"
        else:
            meaning = CLOSE_MEANINGS.get(close_code)
            text = f"the stream closed with {close_code}" + (f" ({meaning})" if meaning else "") + (f": {reason}" if reason else "")
        super().__init__(text, code=None if close_code is None else f"close_{close_code}")

    @classmethod
    def of(cls, exc: ConnectionClosed | OSError) -> StreamClosed:
        frame = exc.rcvd if isinstance(exc, ConnectionClosed) else None
        return cls(frame.code, frame.reason) if frame is not None else cls(None, "")


def stream_url(base_url: str) -> str:
    if base_url.startswith("https://"):
        return "wss://" + base_url[len("https://") :].rstrip("/") + "/v1/stream"
    if base_url.startswith("http://"):
        return "ws://" + base_url[len("http://") :].rstrip("/") + "/v1/stream"
    return base_url


def frame_header(frame_id: int | None, timestamp: float | None, robot: dict[str, float] | None) -> str | None:
    header: dict[str, Any] = {"type": "frame"}
    if frame_id is not None:
        header["frame_id"] = frame_id
    if timestamp is not None:
        header["timestamp"] = timestamp
    if robot is not None:
        header["robot"] = robot
    return json.dumps(header) if len(header) > 1 else None


class Unchanged(enum.Enum):
    """A config field left out: it keeps its value (None, for ``camera``, ``robot`` and ``map_id``, clears it)."""

    UNCHANGED = "unchanged"


UNCHANGED = Unchanged.UNCHANGED


def config_message(
    *,
    budget_ms: float | None = None,
    detector: str | None = None,
    detect_every: int | Literal["auto"] | None = None,
    camera: dict[str, float] | None | Unchanged = UNCHANGED,
    walking_fusion: bool | None = None,
    robot: dict[str, float] | None | Unchanged = UNCHANGED,
    map_id: str | None | Unchanged = UNCHANGED,
) -> str:
    """A ``config`` message with the fields given; None leaves ``budget_ms``, ``detector``,
    ``detect_every`` and ``walking_fusion`` out, and sets ``camera``, ``robot`` and ``map_id`` to none."""
    fields: dict[str, Any] = {
        "budget_ms": budget_ms,
        "detector": detector,
        "detect_every": detect_every,
        "walking_fusion": walking_fusion,
    }
    message: dict[str, Any] = {"type": "config", **{key: value for key, value in fields.items() if value is not None}}
    for key, given in (("camera", camera), ("robot", robot), ("map_id", map_id)):
        if given is not UNCHANGED:
            message[key] = given
    return json.dumps(message)


def stream_protocol_schema() -> dict[str, Any]:
    """The JSON Schema of the stream's text messages, both ways (``$defs``: ``ClientMessage``, ``ServerMessage``)."""
    return dict(json.loads(resources.files("facing.client").joinpath("stream_protocol.schema.json").read_text(encoding="utf-8")))


def parse_message(text: str | bytes) -> StreamResult | dict[str, Any]:
    """A result, or the other messages (config answers, errors) as dicts."""
    message = json.loads(text)
    if message.get("type") == "result":
        return StreamResult.from_json(message)
    return dict(message)


class FacingStream:
    """``with FacingStream(url) as stream: stream.send_frame(jpeg); for r in stream.results(): ...``

    A reader thread takes every message off the socket as it comes, so the server never waits
    on this client; ``results()`` and ``messages`` hand them over.
    """

    def __init__(self, base_url: str = "http://127.0.0.1:8000", api_key: str | None = None, open_timeout_s: float = 10.0) -> None:
        self._stack = ExitStack()  # websockets wants its connection used as a context manager
        try:
            self._ws: ClientConnection = self._stack.enter_context(
                connect(stream_url(base_url), additional_headers=auth_headers(api_key), max_size=None, open_timeout=open_timeout_s)
            )
        except (OSError, TimeoutError, InvalidStatus, InvalidURI) as exc:
            raise FacingClientError(f"cannot open the stream at {stream_url(base_url)}: {exc}") from exc
        self.messages: queue.Queue[StreamResult | dict[str, Any] | None] = queue.Queue()
        self.closed: StreamClosed | None = None  # how the server ended the stream, where it did not end normally
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def __enter__(self) -> FacingStream:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        self._stack.close()
        self._reader.join(timeout=5)

    @property
    def closed_reason(self) -> str | None:
        return None if self.closed is None else str(self.closed)

    def _read(self) -> None:
        try:
            while True:
                self.messages.put(parse_message(self._ws.recv()))
        except ConnectionClosedOK:
            pass
        except (ConnectionClosed, OSError) as exc:
            self.closed = StreamClosed.of(exc)
        finally:
            self.messages.put(None)

    def _closed_error(self, exc: ConnectionClosed | OSError | None = None) -> StreamClosed:
        """What ended the stream: the reader's account if it has one (it reads the close frame)."""
        self._reader.join(timeout=2)
        if self.closed is not None:
            return self.closed
        return StreamClosed.of(exc) if exc is not None else StreamClosed(self._ws.close_code, self._ws.close_reason or "")

    def configure(
        self,
        timeout_s: float = 10.0,
        *,
        budget_ms: float | None = None,
        detector: str | None = None,
        detect_every: int | Literal["auto"] | None = None,
        camera: dict[str, float] | None | Unchanged = UNCHANGED,
        walking_fusion: bool | None = None,
        robot: dict[str, float] | None | Unchanged = UNCHANGED,
        map_id: str | None | Unchanged = UNCHANGED,
    ) -> dict[str, Any]:
        """Change the fields given (see ``config_message``) and wait for the server's answer: the
        stream's whole configuration. A refusal raises ``FacingClientError`` and changes nothing."""
        self._ws.send(
            config_message(
                budget_ms=budget_ms,
                detector=detector,
                detect_every=detect_every,
                camera=camera,
                walking_fusion=walking_fusion,
                robot=robot,
                map_id=map_id,
            )
        )
        while True:
            message = self.messages.get(timeout=timeout_s)
            if message is None:
                raise self._closed_error()
            if isinstance(message, dict) and message.get("type") in ("config", "error"):
                if message["type"] == "error":
                    raise FacingClientError(message["error"]["message"], code=message["error"]["code"])
                return message

    def send_frame(
        self, image: bytes, frame_id: int | None = None, timestamp: float | None = None, robot: dict[str, float] | None = None
    ) -> None:
        header = frame_header(frame_id, timestamp, robot)
        try:
            if header is not None:
                self._ws.send(header)
            self._ws.send(image)
        except (ConnectionClosed, OSError) as exc:
            raise self._closed_error(exc) from None

    def results(self, timeout_s: float = 10.0) -> Iterator[StreamResult]:
        """Results as they come, until the stream closes or none comes for ``timeout_s``; errors are
        skipped. A stream the server ended other than normally raises ``StreamClosed``."""
        while True:
            try:
                message = self.messages.get(timeout=timeout_s)
            except queue.Empty:
                return
            if message is None:
                if self.closed is not None:
                    raise self.closed
                return
            if isinstance(message, StreamResult):
                yield message


class AsyncFacingStream:
    """``async with AsyncFacingStream(url) as stream: await stream.send_frame(jpeg); async for r in stream: ...``"""

    def __init__(self, base_url: str = "http://127.0.0.1:8000", api_key: str | None = None) -> None:
        self.url = stream_url(base_url)
        self.api_key = api_key
        self._ws: AsyncConnection | None = None

    async def __aenter__(self) -> AsyncFacingStream:
        try:
            self._ws = await async_connect(self.url, additional_headers=auth_headers(self.api_key), max_size=None)
        except (OSError, TimeoutError, InvalidStatus, InvalidURI) as exc:
            raise FacingClientError(f"cannot open the stream at {self.url}: {exc}") from exc
        return self

    async def __aexit__(self, *_: object) -> None:
        if self._ws is not None:
            await self._ws.close()

    @property
    def ws(self) -> AsyncConnection:
        if self._ws is None:
            raise FacingClientError("the stream is not open: use 'async with'")
        return self._ws

    async def configure(
        self,
        *,
        budget_ms: float | None = None,
        detector: str | None = None,
        detect_every: int | Literal["auto"] | None = None,
        camera: dict[str, float] | None | Unchanged = UNCHANGED,
        walking_fusion: bool | None = None,
        robot: dict[str, float] | None | Unchanged = UNCHANGED,
        map_id: str | None | Unchanged = UNCHANGED,
    ) -> dict[str, Any]:
        """As ``FacingStream.configure``."""
        await self.ws.send(
            config_message(
                budget_ms=budget_ms,
                detector=detector,
                detect_every=detect_every,
                camera=camera,
                walking_fusion=walking_fusion,
                robot=robot,
                map_id=map_id,
            )
        )
        try:
            async for text in self.ws:
                message = parse_message(text)
                if isinstance(message, dict) and message.get("type") == "config":
                    return message
                if isinstance(message, dict) and message.get("type") == "error":
                    raise FacingClientError(message["error"]["message"], code=message["error"]["code"])
        except ConnectionClosedOK:
            pass
        except (ConnectionClosed, OSError) as exc:
            raise StreamClosed.of(exc) from None
        raise FacingClientError("the stream closed before the config was answered")

    async def send_frame(
        self, image: bytes, frame_id: int | None = None, timestamp: float | None = None, robot: dict[str, float] | None = None
    ) -> None:
        header = frame_header(frame_id, timestamp, robot)
        try:
            if header is not None:
                await self.ws.send(header)
            await self.ws.send(image)
        except (ConnectionClosed, OSError) as exc:
            raise StreamClosed.of(exc) from None

    async def __aiter__(self) -> AsyncIterator[StreamResult]:
        """Results until the stream closes; one the server ended other than normally raises ``StreamClosed``."""
        try:
            async for text in self.ws:
                message = parse_message(text)
                if isinstance(message, StreamResult):
                    yield message
        except ConnectionClosedOK:
            return
        except (ConnectionClosed, OSError) as exc:
            raise StreamClosed.of(exc) from None
