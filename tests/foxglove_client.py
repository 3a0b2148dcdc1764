"""A client of the Foxglove WebSocket protocol, written from its specification
(github.com/foxglove/ws-protocol, ``foxglove.sdk.v1``), and a reader of MCAP recordings: what the
tests use to see Facing's Foxglove view as Foxglove would, with nothing of the server's code.

JSON text messages carry ``serverInfo``, ``advertise`` (the channels, each with its protobuf schema
as a base64 ``FileDescriptorSet``) and ``unadvertise``; a client ``subscribe``s to channels by id
with a subscription id of its own; each message then comes as binary: opcode 1, the subscription
id (uint32 LE), the log time (uint64 LE, nanoseconds), the protobuf payload.
"""

from __future__ import annotations

import base64
import json
import struct
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from websockets.sync.client import ClientConnection, connect

MESSAGE_DATA = 1


def message_class(schema_name: str, schema: bytes) -> Any:
    """The protobuf class of ``schema_name`` from its serialised ``FileDescriptorSet``."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def decoded(message: Any) -> Any:
    """A ``foxglove.messages`` object as its protobuf message, whose fields can be read."""
    schema = message.get_schema()
    return message_class(schema.name, schema.data).FromString(message.encode())


@dataclass
class Received:
    topic: str
    log_time_ns: int
    message: Any

    def stamps_ns(self) -> set[int]:
        """Every ``timestamp`` the message carries, nested ones too (an annotation's points, a scene's
        entities, each transform), in nanoseconds."""
        return stamps_ns(self.message)


def stamps_ns(message: Any) -> set[int]:
    found: set[int] = set()
    for field_descriptor, value in message.ListFields():
        if field_descriptor.message_type is None:
            continue
        values = [value] if hasattr(value, "ListFields") else value  # one message, or a repeated field's
        for item in values:
            if field_descriptor.message_type.full_name == "google.protobuf.Timestamp":
                found.add(item.seconds * 1_000_000_000 + item.nanos)
            else:
                found |= stamps_ns(item)
    return found


@dataclass
class FoxgloveClient:
    ws: ClientConnection
    server_info: dict[str, Any]
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)  # advertised and still there, by id
    subscribed: dict[int, int] = field(default_factory=dict)  # subscription id → channel id
    classes: dict[int, Any] = field(default_factory=dict)  # channel id → protobuf class
    received: list[Received] = field(default_factory=list)

    def topics(self) -> dict[str, dict[str, Any]]:
        return {c["topic"]: c for c in self.channels.values()}

    def handle(self, raw: str | bytes) -> None:
        if isinstance(raw, bytes):
            opcode, subscription, log_time = struct.unpack_from("<BIQ", raw)
            assert opcode == MESSAGE_DATA, f"unexpected binary opcode {opcode}"
            channel = self.subscribed[subscription]
            message = self.classes[channel].FromString(raw[13:])
            self.received.append(Received(self.channels[channel]["topic"], log_time, message))
            return
        message = json.loads(raw)
        if message["op"] == "advertise":
            for channel in message["channels"]:
                self.channels[channel["id"]] = channel
        elif message["op"] == "unadvertise":
            for channel_id in message["channelIds"]:
                self.channels.pop(channel_id, None)

    def pump(self, seconds: float) -> None:
        """Take every message that comes within ``seconds``."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                self.handle(self.ws.recv(timeout=left))
            except TimeoutError:
                return

    def wait_for_topics(self, topics: set[str], timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not topics <= set(self.topics()):
            assert time.monotonic() < deadline, f"never advertised: {sorted(topics - set(self.topics()))}"
            self.pump(0.2)

    def subscribe_all(self) -> None:
        new = [c for c in self.channels.values() if c["id"] not in self.subscribed.values()]
        subscriptions = []
        for channel in new:
            assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf", channel
            subscription = len(self.subscribed) + 1
            self.subscribed[subscription] = channel["id"]
            self.classes[channel["id"]] = message_class(channel["schemaName"], base64.b64decode(channel["schema"]))
            subscriptions.append({"id": subscription, "channelId": channel["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def on(self, topic: str) -> list[Received]:
        return [r for r in self.received if r.topic == topic]


@contextmanager
def connect_foxglove(port: int) -> Iterator[FoxgloveClient]:
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:  # type: ignore[list-item]
        assert ws.subprotocol == "foxglove.sdk.v1"
        info = json.loads(ws.recv(timeout=10))
        assert info["op"] == "serverInfo", info
        yield FoxgloveClient(ws, info)


def read_recording(path: Path) -> list[Received]:
    """Every message of an MCAP recording, decoded by the schema the file carries."""
    out: list[Received] = []
    classes: dict[int, Any] = {}
    with path.open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            assert schema is not None and schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            if schema.id not in classes:
                classes[schema.id] = message_class(schema.name, schema.data)
            out.append(Received(channel.topic, message.log_time, classes[schema.id].FromString(message.data)))
    return out
