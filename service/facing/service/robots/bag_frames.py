"""Frames from a ROS 1 or ROS 2 bag's camera topic, read with ``rosbags`` (no ROS installation).

A topic of ``sensor_msgs/msg/Image`` in the usual encodings, or of ``sensor_msgs/msg/CompressedImage``
(JPEG or PNG), becomes RGB frames stamped with their headers' time (the bag's own record time where
a header has none), in the bag's order. ``sensor_msgs/msg/CameraInfo`` on the topic beside it gives
the intrinsics. A bag that cannot be read says which topic or which message, and the frames read
before it stay read.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from facing.core.errors import FacingError

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMAGE_TYPES = (IMAGE, COMPRESSED)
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
    stamp_s: float  # the header's stamp (seconds), else the bag's record time
    frame_id: str  # the header's frame: the camera's optical frame
    image: NDArray[np.uint8]  # H × W × 3, RGB


@dataclass(frozen=True)
class Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int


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
    data = np.asarray(message.data, dtype=np.uint8)
    if height <= 0 or width <= 0 or step < width * channels * itemsize or data.size < step * height:
        raise BagError(f"{where}: {width}×{height} {encoding} with step {step} does not fit its {data.size} bytes")
    rows = data[: step * height].reshape(height, step)[:, : width * channels * itemsize]
    pixel_type = np.dtype(dtype).newbyteorder(">" if int(message.is_bigendian) else "<")
    pixels: NDArray[Any] = np.ascontiguousarray(rows).view(pixel_type).reshape(height, width, channels)
    image: NDArray[np.uint8] = (pixels >> 8).astype(np.uint8) if dtype is np.uint16 else pixels.astype(np.uint8, copy=False)
    if to_rgb is not None:
        image = np.asarray(cv2.cvtColor(image if channels > 1 else image[:, :, 0], to_rgb), dtype=np.uint8)
    return np.ascontiguousarray(image)


def read_frames(path: Path, topic: str | None = None) -> Iterator[BagFrame]:
    """The camera topic's frames, in the bag's order (``topic`` may be left out where there is one)."""
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([path], default_typestore=typestore)
        reader.open()
    except Exception as exc:  # rosbags raises its own errors for each storage and format
        raise BagError(f"{path}: not a readable ROS bag ({exc})") from exc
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
            stamp = message.header.stamp
            stamp_s = stamp.sec + stamp.nanosec * 1e-9 if (stamp.sec or stamp.nanosec) else recorded_ns * 1e-9
            yield BagFrame(index, stamp_s, str(message.header.frame_id), decode_message(message, connection.msgtype, where))
            index += 1
    finally:
        reader.close()


def chosen_topic_of(path: Path, topic: str | None) -> str:
    """The camera topic of the bag at ``path``: ``topic`` where given and there, else its only one."""
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            return chosen_topic(reader, topic)
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"{path}: not a readable ROS bag ({exc})") from exc


def camera_intrinsics(path: Path, image_topic: str) -> Intrinsics | None:
    """The first ``CameraInfo`` beside the image topic (``…/camera_info`` in its namespace), or None."""
    namespace = image_topic.rsplit("/", 1)[0]
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        infos = [c for c in reader.connections if c.msgtype == CAMERA_INFO and c.topic.rsplit("/", 1)[0] == namespace]
        if not infos:  # an empty list would read every topic
            return None
        for connection, _, raw in reader.messages(connections=infos):
            info: Any = reader.deserialize(raw, connection.msgtype)
            k = np.asarray(info.k, dtype=np.float64)
            if k[0] > 0 and k[4] > 0:
                return Intrinsics(float(k[0]), float(k[4]), float(k[2]), float(k[5]), int(info.width), int(info.height))
    return None
