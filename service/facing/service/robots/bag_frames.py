"""Frames from a ROS 1 or ROS 2 bag's camera topic, read with ``rosbags`` (no ROS installation).

A topic of ``sensor_msgs/msg/Image`` in the usual encodings, or of ``sensor_msgs/msg/CompressedImage``
(JPEG or PNG), becomes RGB frames stamped with their headers' exact stamps (the bag's own record
time where a header has none), in the bag's order, each with its record time and its message as
recorded. ``sensor_msgs/msg/CameraInfo`` gives the intrinsics and the distortion, found where
image_transport puts it: beside the *base* image topic (``/cam/image_raw`` and
``/cam/image_raw/compressed`` both have ``/cam/camera_info``). ``/tf`` and ``/tf_static`` give the
camera's mount and the robot's pose (``read_transforms``). A bag that cannot be read says which
topic or which message, and the frames read before it stay read.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection

from facing.core.errors import FacingError
from facing.service.robots.interfaces import CAMERA_INFO, COMPRESSED, IMAGE, ODOMETRY, TF_MESSAGE, Stamp, as_ros2, typestore

IMAGE_TYPES = (IMAGE, COMPRESSED)
# image_transport's transports: the last name of a topic that carries the base topic's images another way
TRANSPORTS = ("compressed", "compressedDepth", "theora", "zstd", "ffmpeg", "h264")
# CameraInfo's distortion models whose coefficients are OpenCV's (k1, k2, p1, p2, k3[, k4, k5, k6])
PINHOLE_DISTORTIONS = ("plumb_bob", "rational_polynomial")
# encoding → (channels, dtype, what turns the pixels into RGB)
ENCODINGS: dict[str, tuple[int, type[np.generic], int | None]] = {
    "rgb8": (3, np.uint8, None),
    "bgr8": (3, np.uint8, cv2.COLOR_BGR2RGB),
    "rgba8": (4, np.uint8, cv2.COLOR_RGBA2RGB),
    "bgra8": (4, np.uint8, cv2.COLOR_BGRA2RGB),
    "mono8": (1, np.uint8, cv2.COLOR_GRAY2RGB),
    "8UC1": (1, np.uint8, cv2.COLOR_GRAY2RGB),
    "8UC3": (3, np.uint8, cv2.COLOR_BGR2RGB),  # OpenCV's own order, as cv_bridge writes it
    "mono16": (1, np.uint16, cv2.COLOR_GRAY2RGB),
}


class BagError(FacingError):
    code = "bad_bag"


@dataclass(frozen=True)
class BagFrame:
    index: int  # the message's place on its topic, from 0
    stamp: Stamp  # the header's stamp, exactly; else the bag's record time
    log_time_ns: int  # when the bag recorded it
    frame_id: str  # the header's frame: the camera's optical frame
    image: NDArray[np.uint8]  # H × W × 3, RGB
    message: bytes  # the message as ROS 2 CDR of ``msgtype``: copied out unchanged
    msgtype: str

    @property
    def stamp_s(self) -> float:
        return self.stamp.seconds


@dataclass(frozen=True)
class Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    distortion: tuple[float, ...] = ()  # OpenCV's order (k1, k2, p1, p2[, k3[, k4, k5, k6]]); () where none or unknown
    distortion_model: str = field(default="", compare=False)  # CameraInfo's name for it: a model not OpenCV's is said, and ignored


def camera_info_beside(image_topic: str) -> str:
    """Where image_transport puts a camera's ``CameraInfo``: in the namespace of the base image
    topic, so ``/cam/image_raw`` and ``/cam/image_raw/compressed`` both have ``/cam/camera_info``."""
    base = image_topic
    namespace, _, last = image_topic.rpartition("/")
    if last in TRANSPORTS and namespace:
        base = namespace
    return base.rpartition("/")[0] + "/camera_info"


def intrinsics_of(info: Any) -> Intrinsics | None:
    """A ``CameraInfo``'s intrinsics and distortion (any object with its fields), or None where its
    camera matrix is unset (all zeros: an uncalibrated camera)."""
    k = np.asarray(info.k, dtype=np.float64)
    if not (k[0] > 0 and k[4] > 0 and np.isfinite(k).all()):
        return None
    model = str(info.distortion_model)
    d = tuple(float(v) for v in np.asarray(info.d, dtype=np.float64))
    usable = model in PINHOLE_DISTORTIONS and len(d) in (4, 5, 8) and any(d) and all(np.isfinite(d))
    return Intrinsics(float(k[0]), float(k[4]), float(k[2]), float(k[5]), int(info.width), int(info.height), d if usable else (), model)


def image_topics(reader: AnyReader) -> dict[str, str]:
    """Every camera topic of the bag: topic → message type."""
    return {c.topic: c.msgtype for c in reader.connections if c.msgtype in IMAGE_TYPES}


def chosen_topic(reader: AnyReader, topic: str | None) -> str:
    topics = image_topics(reader)
    if topic is None:
        if len(topics) != 1:
            found = ", ".join(sorted(topics)) or "none"
            raise BagError(f"give the camera topic: the bag has {len(topics)} image topics ({found})")
        return next(iter(topics))
    if topic not in topics:
        present = {c.topic: c.msgtype for c in reader.connections}
        if topic in present:
            raise BagError(f"topic {topic} carries {present[topic]}, not {IMAGE} or {COMPRESSED}")
        raise BagError(f"the bag has no topic {topic}; its image topics are {', '.join(sorted(topics)) or 'none'}")
    return topic


def decode_message(message: Any, msgtype: str, where: str) -> NDArray[np.uint8]:
    """One image message as RGB uint8; ``where`` names it in an error."""
    if msgtype == COMPRESSED:
        decoded = cv2.imdecode(np.frombuffer(bytes(message.data), dtype=np.uint8), cv2.IMREAD_COLOR)
        if decoded is None:
            raise BagError(f"{where}: the compressed image ({message.format!r}) does not decode as JPEG or PNG")
        return np.ascontiguousarray(cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB))
    encoding = str(message.encoding)
    if encoding not in ENCODINGS:
        raise BagError(f"{where}: encoding {encoding!r} is not one of {', '.join(ENCODINGS)}")
    channels, dtype, to_rgb = ENCODINGS[encoding]
    height, width, step = int(message.height), int(message.width), int(message.step)
    itemsize = np.dtype(dtype).itemsize
    # A bag's messages hold arrays, a DDS sample bytes: both read without a copy.
    data = np.frombuffer(message.data, dtype=np.uint8) if isinstance(message.data, bytes) else np.asarray(message.data, dtype=np.uint8)
    if height <= 0 or width <= 0 or step < width * channels * itemsize or data.size < step * height:
        raise BagError(f"{where}: {width}×{height} {encoding} with step {step} does not fit its {data.size} bytes")
    rows = data[: step * height].reshape(height, step)[:, : width * channels * itemsize]
    pixel_type = np.dtype(dtype).newbyteorder(">" if int(message.is_bigendian) else "<")
    pixels: NDArray[Any] = np.ascontiguousarray(rows).view(pixel_type).reshape(height, width, channels)
    image: NDArray[np.uint8] = (pixels >> 8).astype(np.uint8) if dtype is np.uint16 else pixels.astype(np.uint8, copy=False)
    if to_rgb is not None:
        image = np.asarray(cv2.cvtColor(image if channels > 1 else image[:, :, 0], to_rgb), dtype=np.uint8)
    return np.ascontiguousarray(image)


def opened(path: Path) -> AnyReader:
    try:
        reader = AnyReader([path], default_typestore=typestore())
        reader.open()
    except Exception as exc:  # rosbags raises its own errors for each storage and format
        raise BagError(f"{path}: not a readable ROS bag ({exc})") from exc
    return reader


def as_cdr(reader: AnyReader, connection: Connection, raw: bytes, message: Any) -> bytes:
    """A message as ROS 2 CDR: as recorded where the bag is a ROS 2 one, else serialised anew."""
    ext = connection.ext
    if getattr(ext, "serialization_format", None) == "cdr":
        return bytes(raw)
    return bytes(typestore().serialize_cdr(as_ros2(message, connection.msgtype), connection.msgtype))


def read_frames(path: Path, topic: str | None = None) -> Iterator[BagFrame]:
    """The camera topic's frames, in the bag's order (``topic`` may be left out where there is one)."""
    reader = opened(path)
    try:
        chosen = chosen_topic(reader, topic)
        connections = [c for c in reader.connections if c.topic == chosen]
        index = 0
        messages = reader.messages(connections=connections)
        while True:
            try:
                connection, recorded_ns, raw = next(messages)
            except StopIteration:
                return
            except Exception as exc:
                raise BagError(f"{path}: {chosen}, after message {index}: the bag ends or breaks there ({exc})") from exc
            where = f"{chosen}, message {index}"
            try:
                message: Any = reader.deserialize(raw, connection.msgtype)
            except Exception as exc:
                raise BagError(f"{where}: does not deserialize as {connection.msgtype} ({exc})") from exc
            stamp = Stamp.of(message.header.stamp)
            if stamp == Stamp(0, 0):
                stamp = Stamp.from_ns(recorded_ns)
            image = decode_message(message, connection.msgtype, where)
            cdr = as_cdr(reader, connection, raw, message)
            yield BagFrame(index, stamp, int(recorded_ns), str(message.header.frame_id), image, cdr, connection.msgtype)
            index += 1
    finally:
        reader.close()


@dataclass(frozen=True)
class TfRecord:
    """One ``tf2_msgs/msg/TFMessage`` of the bag: copied into the output as recorded."""

    static: bool
    log_time_ns: int
    message: Any  # the deserialised message: its transforms
    cdr: bytes


def read_transforms(path: Path) -> list[TfRecord]:
    """Every ``/tf`` and ``/tf_static`` message of the bag, in its order. A bag is read whole
    before its frames: a frame's transform may be interpolated from a sample recorded after it."""
    reader = opened(path)
    try:
        connections = [c for c in reader.connections if c.topic in ("/tf", "/tf_static") and c.msgtype == TF_MESSAGE]
        if not connections:  # an empty list would read every topic
            return []
        records = []
        for connection, recorded_ns, raw in reader.messages(connections=connections):
            try:
                message: Any = reader.deserialize(raw, connection.msgtype)
            except Exception as exc:
                raise BagError(f"{connection.topic} at {recorded_ns} ns: does not deserialize as {TF_MESSAGE} ({exc})") from exc
            records.append(TfRecord(connection.topic == "/tf_static", int(recorded_ns), message, as_cdr(reader, connection, raw, message)))
        return records
    finally:
        reader.close()


def read_odometry(path: Path, topic: str) -> Iterator[Any]:
    """The ``nav_msgs/msg/Odometry`` messages on ``topic``, in the bag's order (none where it has none)."""
    reader = opened(path)
    try:
        connections = [c for c in reader.connections if c.topic == topic and c.msgtype == ODOMETRY]
        if not connections:
            return
        for connection, recorded_ns, raw in reader.messages(connections=connections):
            try:
                yield reader.deserialize(raw, connection.msgtype)
            except Exception as exc:
                raise BagError(f"{topic} at {recorded_ns} ns: does not deserialize as {ODOMETRY} ({exc})") from exc
    finally:
        reader.close()


def offered_qos(path: Path, topic: str) -> list[Any]:
    """The QoS profiles a ROS 2 bag's topic was recorded with (none for a ROS 1 bag)."""
    reader = opened(path)
    try:
        for connection in reader.connections:
            if connection.topic == topic:
                return list(getattr(connection.ext, "offered_qos_profiles", []) or [])
        return []
    finally:
        reader.close()


def chosen_topic_of(path: Path, topic: str | None) -> str:
    """The camera topic of the bag at ``path``: ``topic`` where given and there, else its only one."""
    reader = opened(path)
    try:
        return chosen_topic(reader, topic)
    finally:
        reader.close()


def camera_intrinsics(path: Path, info_topic: str) -> Intrinsics | None:
    """The first calibrated ``CameraInfo`` on ``info_topic``, or None where the bag has none."""
    reader = opened(path)
    try:
        infos = [c for c in reader.connections if c.msgtype == CAMERA_INFO and c.topic == info_topic]
        if not infos:  # an empty list would read every topic
            return None
        for connection, _, raw in reader.messages(connections=infos):
            found = intrinsics_of(reader.deserialize(raw, connection.msgtype))
            if found is not None:
                return found
        return None
    finally:
        reader.close()
