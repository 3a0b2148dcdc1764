"""A ROS 2 bag of camera frames, written with ``rosbags``: the robots page's example bag from a video,
the tests' bags, and a command for users to make one.

    python -m facing.service.robots.camera_bag vtest.avi /tmp/vtest-bag --frames 40            # MCAP, raw rgb8
    python -m facing.service.robots.camera_bag vtest.avi /tmp/vtest-db --compressed --storage sqlite3
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from facing.service.robots.bag_frames import Intrinsics, camera_info_beside
from facing.service.robots.interfaces import CAMERA_INFO, COMPRESSED, IMAGE, Stamp

Storage = Literal["mcap", "sqlite3"]
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)


def stamp(seconds: float) -> Any:
    exact = Stamp.from_ns(round(seconds * 1e9))
    return TYPESTORE.types["builtin_interfaces/msg/Time"](sec=exact.sec, nanosec=exact.nanosec)


def image_message(rgb: NDArray[np.uint8], seconds: float, frame_id: str, encoding: str = "rgb8") -> Any:
    """A ``sensor_msgs/msg/Image`` of an RGB frame, as ``rgb8`` or ``bgr8``."""
    pixels = rgb if encoding == "rgb8" else cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    height, width = pixels.shape[:2]
    header = TYPESTORE.types["std_msgs/msg/Header"](stamp=stamp(seconds), frame_id=frame_id)
    return TYPESTORE.types[IMAGE](
        header=header, height=height, width=width, encoding=encoding, is_bigendian=0, step=width * 3, data=pixels.reshape(-1)
    )


def compressed_message(rgb: NDArray[np.uint8], seconds: float, frame_id: str, quality: int = 90) -> Any:
    """A ``sensor_msgs/msg/CompressedImage`` of an RGB frame, as JPEG."""
    jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])[1]
    header = TYPESTORE.types["std_msgs/msg/Header"](stamp=stamp(seconds), frame_id=frame_id)
    return TYPESTORE.types[COMPRESSED](header=header, format="jpeg", data=np.asarray(jpeg, dtype=np.uint8).reshape(-1))


def camera_info_message(intrinsics: Intrinsics, seconds: float, frame_id: str) -> Any:
    k = [intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0, 1.0]
    p = [intrinsics.fx, 0.0, intrinsics.cx, 0.0, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    types = TYPESTORE.types
    return types[CAMERA_INFO](
        header=types["std_msgs/msg/Header"](stamp=stamp(seconds), frame_id=frame_id),
        height=intrinsics.height,
        width=intrinsics.width,
        distortion_model="plumb_bob",
        d=np.array(intrinsics.distortion or (0.0,) * 5, dtype=np.float64),
        k=np.array(k),
        r=np.eye(3).reshape(-1),
        p=np.array(p),
        binning_x=0,
        binning_y=0,
        roi=types["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def write_camera_bag(
    path: Path,
    frames: Iterable[tuple[float, NDArray[np.uint8]]],
    topic: str | None = None,
    compressed: bool = False,
    storage: Storage = "mcap",
    intrinsics: Intrinsics | None = None,
    frame_id: str = "camera_optical_frame",
    encoding: str = "rgb8",
) -> int:
    """Frames (seconds, RGB) as one camera topic of a new bag at ``path`` (a folder), laid out as
    image_transport lays a camera's topics (``/camera/image_raw``, or ``/camera/image_raw/compressed``
    where ``compressed``, unless ``topic`` says otherwise), with a ``/camera/camera_info`` where
    ``intrinsics`` are given; the number of frames written."""
    msgtype = COMPRESSED if compressed else IMAGE
    topic = topic or ("/camera/image_raw/compressed" if compressed else "/camera/image_raw")
    count = 0
    with Writer(path, version=8, storage_plugin=STORAGES[storage]) as writer:
        images = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
        info = writer.add_connection(camera_info_beside(topic), CAMERA_INFO, typestore=TYPESTORE) if intrinsics else None
        for seconds, rgb in frames:
            message = compressed_message(rgb, seconds, frame_id) if compressed else image_message(rgb, seconds, frame_id, encoding)
            nanoseconds = int(round(seconds * 1e9))
            writer.write(images, nanoseconds, TYPESTORE.serialize_cdr(message, msgtype))
            if info is not None and intrinsics is not None:
                writer.write(info, nanoseconds, TYPESTORE.serialize_cdr(camera_info_message(intrinsics, seconds, frame_id), CAMERA_INFO))
            count += 1
    return count


def video_frames(video: Path, count: int, fps: float | None = None) -> Iterable[tuple[float, NDArray[np.uint8]]]:
    """The first ``count`` frames of a video as (seconds, RGB), timed at its own rate (or ``fps``)."""
    capture = cv2.VideoCapture(str(video))
    if not capture.isOpened():
        raise SystemExit(f"cannot open the video {video}")
    rate = fps or capture.get(cv2.CAP_PROP_FPS) or 10.0
    try:
        for index in range(count):
            ok, bgr = capture.read()
            if not ok:
                return
            yield index / rate, np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    finally:
        capture.release()


def intrinsics_of(text: str) -> tuple[float, float, float, float]:
    try:
        fx, fy, cx, cy = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--intrinsics takes fx,fy,cx,cy in pixels, not {text!r}") from None
    return fx, fy, cx, cy


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m facing.service.robots.camera_bag", description=__doc__.splitlines()[0])
    parser.add_argument("video", type=Path)
    parser.add_argument("out", type=Path, help="the bag to write (a folder that must not exist)")
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--topic", help="default /camera/image_raw, or /camera/image_raw/compressed with --compressed")
    parser.add_argument("--compressed", action="store_true", help="sensor_msgs/msg/CompressedImage (JPEG) instead of Image (rgb8)")
    parser.add_argument("--storage", choices=sorted(STORAGES), default="mcap")
    parser.add_argument(
        "--intrinsics", type=intrinsics_of, help="fx,fy,cx,cy in pixels: a sensor_msgs/msg/CameraInfo beside the images (floor positions)"
    )
    args = parser.parse_args(argv)
    frames = list(video_frames(args.video, args.frames))
    intrinsics = None
    if args.intrinsics is not None and frames:
        height, width = frames[0][1].shape[:2]
        fx, fy, cx, cy = args.intrinsics
        intrinsics = Intrinsics(fx, fy, cx, cy, width, height)
    written = write_camera_bag(args.out, frames, args.topic, args.compressed, args.storage, intrinsics)
    print(
        f"wrote {written} frames on {args.topic or ('/camera/image_raw/compressed' if args.compressed else '/camera/image_raw')} to {args.out}"
    )


if __name__ == "__main__":
    main()
