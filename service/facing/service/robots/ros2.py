"""``python -m facing.service.robots.ros2``: Facing as a live ROS 2 node, over Eclipse Cyclone DDS
(``cyclonedds``, its C library in the wheel; no ROS installation). Cyclone DDS is ROS 2's Tier-1
middleware ``rmw_cyclonedds_cpp``, so on the wire this is a ROS 2 node: topics as ROS 2 names them
(``/x`` is ``rt/x``), types as ``pkg::msg::dds_::Type_`` (``interfaces.py``), the domain from
``ROS_DOMAIN_ID``.

    python -m facing.service.robots.ros2 --image-topic /front_cam/image_raw/compressed
    RMW_IMPLEMENTATION=rmw_cyclonedds_cpp ros2 topic echo /facing/positions

It subscribes to the camera (raw ``sensor_msgs/msg/Image`` or image_transport's ``…/compressed``),
its ``CameraInfo`` where image_transport puts it, ``/tf`` and ``/tf_static`` (and ``/odom`` where tf
lacks the robot's odometry); each frame goes
through a stream's frame path (tracking, the stream's budget; the latest frame wins and the ones
it replaced are counted; the next frame is detected while the one before is finished, as
``stream.pipeline`` says), placed with the camera's mount and the robot's pose at the frame's own
stamp (``situation.py``). Every answer (``answers.py``: ``/facing/persons``, ``/facing/positions``,
``/facing/markers``, ``/facing/goal``, ``/facing/second_look``, people's frames on ``/tf``) carries its
image's stamp exactly. QoS as ROS 2's conventions (``qos.py``). SIGINT and SIGTERM stop it cleanly.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

import numpy as np

from facing.core.errors import FacingError
from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.frames.stages import TwoStages
from facing.service.frames.stream import DetectedFrame, StreamFrames
from facing.service.robots.answers import TOPICS, FrameNames, frame_messages
from facing.service.robots.bag_frames import Intrinsics, camera_info_beside, decode_message, intrinsics_of
from facing.service.robots.interfaces import CAMERA_INFO, COMPRESSED, IMAGE, ODOMETRY, TF_MESSAGE, Stamp, dds_type, to_dds
from facing.service.robots.qos import LATCHED_READER, RELIABLE, SENSOR_DATA, Profile
from facing.service.robots.refusals import REFUSED, refuse
from facing.service.robots.situation import Fallbacks, Odometry, Situation, add_situation_flags, add_transforms, fallbacks_of, names_of
from facing.service.robots.transforms import TransformBuffer

log = logging.getLogger("facing")
# A live robot's tf arrives a little after the images it belongs to: a frame may use the last
# sample this far past it rather than wait (tf2's MessageFilter would wait instead).
TF_EXTRAPOLATION_NS = 200_000_000


def dds_topic(name: str) -> str:
    """ROS 2's DDS topic of a ROS topic name: ``/facing/goal`` is ``rt/facing/goal``."""
    return "rt/" + name.lstrip("/")


@dataclass(frozen=True)
class NodeOptions:
    image_topic: str = "/camera/image_raw"
    camera_info_topic: str | None = None  # None: image_transport's, beside the base image topic
    names: FrameNames = field(default_factory=FrameNames)
    fallbacks: Fallbacks = field(default_factory=Fallbacks)
    domain_id: int = 0
    odom_topic: str = "/odom"

    @property
    def info_topic(self) -> str:
        return self.camera_info_topic or camera_info_beside(self.image_topic)

    @property
    def image_type(self) -> str:
        return COMPRESSED if self.image_topic.rstrip("/").endswith("/compressed") else IMAGE


@dataclass
class Counts:
    received: int = 0
    answered: int = 0
    replaced: int = 0  # frames a newer one replaced before their turn (the latest wins)
    failed: int = 0
    ages_ms: deque[float] = field(default_factory=lambda: deque(maxlen=1000))  # arrival to answer sent, the last frames'

    def line(self) -> str:
        text = f"{self.received} frames received, {self.answered} answered, {self.replaced} replaced by a newer one, {self.failed} failed"
        if self.ages_ms:
            p50, p95 = np.percentile(np.asarray(self.ages_ms), [50, 95])
            text += f"; answered {p50:.0f} ms (p50) and {p95:.0f} ms (p95) after their arrival"
        return text


Arrival = tuple[Any, int]  # a frame's sample as DDS gave it, and when it came (``time.time_ns``)


class LatestFrame:
    """The newest frame not yet taken; a frame put over an untaken one replaces it (and is counted)."""

    def __init__(self, counts: Counts) -> None:
        self.counts = counts
        self.waiting: Arrival | None = None
        self.ready = threading.Condition()

    def put(self, sample: Any, received_ns: int) -> None:
        with self.ready:
            self.counts.received += 1
            if self.waiting is not None:
                self.counts.replaced += 1
            self.waiting = (sample, received_ns)
            self.ready.notify()

    def take(self, timeout_s: float) -> Arrival | None:
        with self.ready:
            if self.waiting is None:
                self.ready.wait(timeout_s)
            taken, self.waiting = self.waiting, None
            return taken


class FacingNode:
    """The node's readers, writers and frame path; ``run`` answers frames until ``stop`` is set."""

    def __init__(self, networks: Networks, budget_ms: float, options: NodeOptions, pipelined: bool = True, take_late: bool = False) -> None:
        from cyclonedds.domain import DomainParticipant

        self.options = options
        self.pipelined = pipelined  # stream.pipeline: the next frame detected while the one before is finished
        self.take_late = take_late  # stream.handoff 'late'
        self.counts = Counts()
        self.latest = LatestFrame(self.counts)
        self.lock = threading.Lock()  # the tf buffer and the intrinsics: written by DDS's threads, read by the frame's
        self.transforms = TransformBuffer(cache_s=10.0, extrapolation_ns=TF_EXTRAPOLATION_NS)
        self.intrinsics: Intrinsics | None = None
        self.situation = Situation(options.names, options.fallbacks, self.transforms)
        self.odometry = Odometry(self.transforms)
        self.frames = StreamFrames(networks, budget_ms)
        self.participant = DomainParticipant(options.domain_id)
        self.readers = [
            self.reader(options.image_topic, options.image_type, SENSOR_DATA, self.on_images),
            # Best effort reads a camera driver's CameraInfo whatever its reliability.
            self.reader(options.info_topic, CAMERA_INFO, Profile(reliable=False, depth=1, transient_local=False), self.on_camera_info),
            self.reader(
                "/tf",
                TF_MESSAGE,
                Profile(reliable=True, depth=100, transient_local=False),
                self.on_transforms(static=False),
                ignore_local=True,
            ),
            self.reader("/tf_static", TF_MESSAGE, LATCHED_READER, self.on_transforms(static=True)),
            self.reader(options.odom_topic, ODOMETRY, Profile(reliable=False, depth=50, transient_local=False), self.on_odometry),
        ]
        self.writers = {name: self.writer(name, msgtype, RELIABLE) for name, msgtype in TOPICS.items()}
        log.info(
            "ROS 2 domain %d: reading %s (%s), %s, /tf, /tf_static and %s; answering on %s",
            options.domain_id,
            options.image_topic,
            options.image_type,
            options.info_topic,
            options.odom_topic,
            ", ".join(TOPICS),
        )

    def reader(self, name: str, msgtype: str, profile: Profile, on_data: Callable[[Any], None], ignore_local: bool = False) -> Any:
        from cyclonedds.core import Listener
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        topic = Topic(self.participant, dds_topic(name), dds_type(msgtype))
        return DataReader(self.participant, topic, qos=profile.dds(ignore_local), listener=Listener(on_data_available=on_data))  # type: ignore[no-untyped-call]

    def writer(self, name: str, msgtype: str, profile: Profile) -> Any:
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        return DataWriter(self.participant, Topic(self.participant, dds_topic(name), dds_type(msgtype)), qos=profile.dds())

    def on_images(self, reader: Any) -> None:
        received_ns = time.time_ns()
        for sample in reader.take(N=64):
            self.latest.put(sample, received_ns)

    def on_camera_info(self, reader: Any) -> None:
        for sample in reader.take(N=16):
            found = intrinsics_of(sample)
            with self.lock:
                if found is not None and self.intrinsics is None:
                    log.info(
                        "camera intrinsics from %s: fx %.1f, fy %.1f, cx %.1f, cy %.1f",
                        self.options.info_topic,
                        found.fx,
                        found.fy,
                        found.cx,
                        found.cy,
                    )
                self.intrinsics = found or self.intrinsics

    def on_transforms(self, static: bool) -> Callable[[Any], None]:
        def take(reader: Any) -> None:
            for sample in reader.take(N=256):
                with self.lock:
                    try:
                        add_transforms(self.transforms, sample, static)
                    except FacingError as exc:
                        self.situation.once(f"bad-tf-{exc}", f"tf: {exc}")

        return take

    def on_odometry(self, reader: Any) -> None:
        for sample in reader.take(N=256):
            with self.lock:
                try:
                    if self.odometry.add(sample):
                        self.situation.once("odometry", f"the robot's pose from {self.options.odom_topic}, where /tf has none")
                except FacingError as exc:
                    self.situation.once(f"bad-odometry-{exc}", f"{self.options.odom_topic}: {exc}")

    def run(self, stop: threading.Event) -> Counts:
        """Answers the latest frame, one after another, until ``stop`` is set; with ``pipelined``
        the next frame is detected while the one before is finished (both cores at work)."""
        TwoStages(self.detect, self.finish, self.pipelined, self.take_late).run(self.arrivals(stop))
        return self.counts

    def arrivals(self, stop: threading.Event) -> Iterator[Arrival]:
        """The latest frame each time one has come, until ``stop`` is set."""
        while not stop.is_set():
            if (taken := self.latest.take(timeout_s=0.2)) is not None:
                yield taken

    def detect(self, arrival: Arrival) -> tuple[Stamp, str, DetectedFrame]:
        """A frame's first stage: decoded, placed by tf at its own stamp, and detected."""
        sample, _ = arrival
        stamp = Stamp.of(sample.header.stamp)
        camera_frame = str(sample.header.frame_id)
        image = decode_message(sample, self.options.image_type, f"{self.options.image_topic} at {stamp.sec}.{stamp.nanosec:09d}")
        with self.lock:
            if self.intrinsics is None:
                self.situation.once("no-camera-info", f"no CameraInfo on {self.options.info_topic} yet: no floor positions, no goals")
            camera = self.situation.camera(self.intrinsics, camera_frame, stamp)
            robot = self.situation.robot(stamp)
        return stamp, camera_frame, self.frames.detect(image, stamp.seconds, robot, camera=camera)

    def finish(self, arrival: Arrival, detected: tuple[Stamp, str, DetectedFrame] | Exception) -> None:
        """A frame's second stage: its people read and tracked, its answers written, in the frames' order."""
        try:
            if isinstance(detected, Exception):
                raise detected
            stamp, camera_frame, frame = detected
            answer = self.frames.finish(frame)
        except FacingError as exc:
            self.counts.failed += 1
            with self.lock:  # the situation's log-once set is the DDS threads' too
                self.situation.once(f"frame-{type(exc).__name__}", f"a frame was not answered: {exc}")
            return
        for made in frame_messages(stamp, camera_frame, answer, self.options.names):
            self.writers[made.topic].write(to_dds(made.message, made.msgtype))
        self.counts.answered += 1
        self.counts.ages_ms.append((time.time_ns() - arrival[1]) / 1e6)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m facing.service.robots.ros2", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--image-topic", default="/camera/image_raw", help="the camera: Image, or CompressedImage where it ends in /compressed"
    )
    add_situation_flags(parser)
    parser.add_argument(
        "--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0), help="default: ROS_DOMAIN_ID, else 0"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="facing ros2: %(message)s")
    options = NodeOptions(
        image_topic=args.image_topic,
        camera_info_topic=args.camera_info_topic,
        names=names_of(args),
        fallbacks=fallbacks_of(args),
        domain_id=args.domain_id,
        odom_topic=args.odom_topic,
    )
    stop = threading.Event()

    def stopping(signum: int, frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, stopping)
    signal.signal(signal.SIGTERM, stopping)
    try:
        settings = load_settings([])
        stream = settings.stream
        node = FacingNode(Networks.load(settings), stream.budget_ms, options, stream.pipeline, stream.handoff == "late")
    except REFUSED as exc:
        return refuse("ros2", exc)
    log.info("ready")
    counts = node.run(stop)
    log.info("stopped: %s", counts.line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
