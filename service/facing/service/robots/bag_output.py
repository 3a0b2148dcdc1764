"""The bag the bag command writes (MCAP, ROS 2): under a temporary name while it is written, so
that nothing at the output's name ever looks complete before it is. ``finish`` renames it to its
name; ``abandon`` (a failure, Ctrl-C) keeps what was written as ``<name>.partial``, finalised and
readable, or nothing where no frame was written.

Each topic offers the QoS profile ROS 2 gives its kind (``qos.py``; the input's own profiles for
copied topics), so ``ros2 bag play`` republishes ``/tf_static`` latched and the answers reliably.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer

from facing.service.robots.bag_frames import BagError
from facing.service.robots.interfaces import typestore
from facing.service.robots.qos import LATCHED, RELIABLE


def partial_path(out: Path) -> Path:
    return out.with_name(out.name + ".partial")


def refuse_taken(out: Path) -> None:
    """A run never writes over a bag, nor over an earlier run's partial one."""
    for taken in (out, partial_path(out)):
        if taken.exists():
            raise BagError(f"{taken} exists: the output bag must be a new folder")


class OutputBag:
    """A new bag at ``out``, written elsewhere until it is whole."""

    def __init__(self, out: Path) -> None:
        refuse_taken(out)
        self.out = out
        self.scratch = out.with_name(f".{out.name}.writing-{os.getpid()}")
        shutil.rmtree(self.scratch, ignore_errors=True)  # an earlier run of this process id that died unfinished
        self.scratch.mkdir(parents=True)
        self.writer = Writer(self.scratch / out.name, version=8, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, Connection] = {}
        self.frames = 0

    def connection(self, topic: str, msgtype: str, qos: list[Qos] | None = None) -> Connection:
        if topic not in self.connections:
            profiles = qos if qos else [(LATCHED if topic == "/tf_static" else RELIABLE).bag()]
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=typestore(), offered_qos_profiles=profiles)
        return self.connections[topic]

    def write_cdr(self, topic: str, msgtype: str, log_time_ns: int, cdr: bytes, qos: list[Qos] | None = None) -> None:
        self.writer.write(self.connection(topic, msgtype, qos), log_time_ns, cdr)

    def write(self, topic: str, msgtype: str, log_time_ns: int, message: Any) -> None:
        self.write_cdr(topic, msgtype, log_time_ns, bytes(typestore().serialize_cdr(message, msgtype)))

    def finish(self) -> Path:
        self.writer.close()
        (self.scratch / self.out.name).rename(self.out)
        self.scratch.rmdir()
        return self.out

    def abandon(self) -> Path | None:
        """Closes the bag; keeps it as ``<out>.partial`` where any frame was written, else removes it."""
        try:
            self.writer.close()
        finally:
            kept = None
            if self.frames:
                kept = partial_path(self.out)
                (self.scratch / self.out.name).rename(kept)
            shutil.rmtree(self.scratch, ignore_errors=True)
        return kept
