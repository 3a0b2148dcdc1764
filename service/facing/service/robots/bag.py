"""``python -m facing.service.robots.bag IN OUT``: a ROS 2 (or ROS 1) bag's camera frames through
Facing, exactly as a stream of them would go (tracks over the frames), into a new bag of its
answers (``answers.py`` lists the topics), each stamped with its image's stamp and logged at its
image's record time.

    python -m facing.service.robots.bag run.bag facing-run --topic /camera/image_raw
    python -m facing.service.robots.bag run.bag facing-run --camera-height-m 1.2 --camera-pitch-rad 0.1 --robot 2,1,0.5 --images

Every frame is detected whole and every person gets landmarks (a bag is not read against the
clock). The intrinsics and distortion come from the bag's ``CameraInfo`` where image_transport puts
it (or ``--camera-info-topic``); the camera's mount from the bag's ``/tf_static`` and ``/tf`` (base
frame ← the image's frame), else ``--camera-height-m`` and ``--camera-pitch-rad``; the robot's pose
at each frame from ``/tf`` (map ← base; ``/odom``'s odometry where tf lacks it), else ``--robot``. The output carries the input's ``/tf``
and ``/tf_static`` and what was assumed in their place, so RViz shows people, goals and robot
together. Settings of the service apply (``FACING_*``). The output is written under a temporary
name: a run that fails or is stopped leaves ``OUT.partial`` (said on exit) or nothing, never a bag
at ``OUT`` that looks complete.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

import numpy as np
from pydantic import ValidationError
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from facing.core.errors import FacingError, validation_message
from facing.core.geometry import LEVEL_FROM_OPTICAL, CameraModel, camera_rotation
from facing.service.config.settings import FoxgloveSettings, load_settings
from facing.service.foxglove.view import FoxgloveView
from facing.service.frames.networks import Networks
from facing.service.frames.stages import TwoStages
from facing.service.frames.stream import DetectedFrame, StreamChange, StreamFrames
from facing.service.planning.planner import Pose2D
from facing.service.robots.answers import FrameNames, frame_messages, tf_message, transform
from facing.service.robots.bag_frames import (
    BagError,
    BagFrame,
    camera_info_beside,
    camera_intrinsics,
    chosen_topic_of,
    offered_qos,
    read_frames,
    read_odometry,
    read_transforms,
)
from facing.service.robots.bag_output import OutputBag, refuse_taken
from facing.service.robots.interfaces import CAMERA_INFO, TF_MESSAGE
from facing.service.robots.qos import SENSOR_DATA
from facing.service.robots.refusals import REFUSED, refuse
from facing.service.robots.situation import Fallbacks, Odometry, Situation, add_situation_flags, add_transforms, fallbacks_of, names_of
from facing.service.robots.transforms import TransformBuffer

UNHURRIED_BUDGET_MS = 1e9  # a bag is read at its own pace: landmarks for everyone, every frame detected
log = logging.getLogger("facing")
BAG_CACHE_S = 1e9  # a bag's transforms are read whole before its frames, and every sample stays (decades)


class Pace:
    """Waits so that frames go out as far apart as their stamps are (the first at once)."""

    def __init__(self) -> None:
        self.first: tuple[float, float] | None = None  # (stamp, monotonic clock) of the first frame

    def wait_for(self, stamp_s: float) -> None:
        now = time.monotonic()
        if self.first is None:
            self.first = (stamp_s, now)
            return
        time.sleep(max(0.0, self.first[1] + (stamp_s - self.first[0]) - now))


@dataclass(frozen=True)
class Placed:
    """Where a frame's camera and robot were, looked up at its stamp in its first stage, and
    whether tf said so (else the output bag carries what was assumed)."""

    camera: CameraModel | None
    robot: Pose2D | None
    camera_from_tf: bool
    robot_from_tf: bool


@dataclass(frozen=True)
class BagRun:
    frames: int
    persons: int
    topic: str
    out: Path


class PartialBag(BagError):
    """A run stopped by a failure: what was written before it is kept, and where."""

    def __init__(self, cause: str, kept: Path | None, frames: int) -> None:
        where = f"the {frames} frames before it are in {kept} (a partial bag)" if kept else "no frame was written, so no bag was left"
        super().__init__(f"{cause}; {where}")
        self.kept = kept


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during a run, with what it left."""

    def __init__(self, kept: Path | None, frames: int) -> None:
        super().__init__(f"stopped after {frames} frames" + (f"; they are in {kept} (a partial bag)" if kept else "; no bag was left"))
        self.kept = kept


def run_bag(
    source: Path,
    out: Path,
    topic: str | None = None,
    camera_height_m: float | None = None,
    camera_pitch_rad: float = 0.0,
    robot: Pose2D | None = None,
    copy_images: bool = False,
    service_args: list[str] | None = None,
    progress: bool = True,
    foxglove: FoxgloveSettings | None = None,
    realtime: bool = False,
    networks: Networks | None = None,
    camera_info_topic: str | None = None,
    names: FrameNames | None = None,
    odom_topic: str = "/odom",
) -> BagRun:
    """Read ``source``'s camera topic, write Facing's answers to the new bag ``out`` (MCAP); with
    ``foxglove``, show them on a live Foxglove view (topics ``/facing/bag/…``) or record that view.
    ``realtime`` paces the frames by the bag's stamps, for a live view to be watched. ``networks``:
    models already loaded (the caller's), instead of the ones ``service_args`` make."""
    refuse_taken(out)
    chosen = chosen_topic_of(source, topic)
    info_topic = camera_info_topic or camera_info_beside(chosen)
    intrinsics = camera_intrinsics(source, info_topic)
    fallbacks = Fallbacks(camera_height_m, camera_pitch_rad, robot)
    if intrinsics is None:
        where = f"no calibrated {CAMERA_INFO} on {info_topic}" + ("" if camera_info_topic else f" (image_transport's place for {chosen}'s)")
        if camera_info_topic or camera_height_m is not None or robot is not None:
            raise BagError(f"{where}: floor positions and goals need the camera's intrinsics; name its topic with --camera-info-topic")
        log.warning("%s: no floor positions and no goals, orientations only", where)
    settings = load_settings(service_args or [])
    loaded = networks or Networks.load(settings)
    # After the models: a port or a file is taken only once everything before it has loaded.
    view = None if foxglove is None else FoxgloveView.configured(foxglove)
    try:
        bag = OutputBag(out)
        try:
            return run_frames(
                loaded,
                view,
                source,
                bag,
                chosen,
                intrinsics,
                fallbacks,
                names or FrameNames(),
                copy_images,
                progress,
                realtime,
                odom_topic,
                settings.stream.pipeline,
                settings.stream.handoff == "late",
            )
        except FacingError as exc:
            raise PartialBag(str(exc), bag.abandon(), bag.frames) from exc
        except KeyboardInterrupt:
            raise Interrupted(bag.abandon(), bag.frames) from None
        except BaseException:
            bag.abandon()
            raise
    finally:
        if view is not None:
            view.close()


def run_frames(
    networks: Networks,
    foxglove: FoxgloveView | None,
    source: Path,
    bag: OutputBag,
    chosen: str,
    intrinsics: object,
    fallbacks: Fallbacks,
    names: FrameNames,
    copy_images: bool,
    progress: bool,
    realtime: bool,
    odom_topic: str = "/odom",
    pipelined: bool = True,
    take_late: bool = False,
) -> BagRun:
    transforms = TransformBuffer(cache_s=BAG_CACHE_S)
    for record in read_transforms(source):
        add_transforms(transforms, record.message, record.static)
        bag.write_cdr("/tf_static" if record.static else "/tf", TF_MESSAGE, record.log_time_ns, record.cdr)
    odometry = Odometry(transforms)
    odometry_used = sum(odometry.add(message) for message in read_odometry(source, odom_topic))
    if odometry_used:
        log.info("the robot's pose from %d odometry messages on %s where /tf has none", odometry_used, odom_topic)
    situation = Situation(names, fallbacks, transforms)
    frames = StreamFrames(networks, UNHURRIED_BUDGET_MS)
    frames.configure(StreamChange(detect_every=1))
    image_qos = offered_qos(source, chosen) or [SENSOR_DATA.bag()]
    view = None if foxglove is None else foxglove.stream("bag")
    persons = 0
    assumed_mount = False
    pace = Pace() if realtime else None

    def detect(frame: BagFrame) -> tuple[Placed, DetectedFrame]:
        if pace is not None:
            pace.wait_for(frame.stamp_s)
        camera = situation.camera(intrinsics, frame.frame_id, frame.stamp)  # type: ignore[arg-type]
        robot = situation.robot(frame.stamp)
        placed = Placed(camera, robot, situation.camera_from_tf, situation.robot_from_tf)
        return placed, frames.detect(frame.image, frame.stamp_s, robot, camera=camera)

    def finish(frame: BagFrame, detected: tuple[Placed, DetectedFrame] | Exception) -> None:
        nonlocal persons, assumed_mount
        if isinstance(detected, Exception):
            raise detected
        placed, first_stage = detected
        answer = frames.finish(first_stage)
        for made in frame_messages(frame.stamp, frame.frame_id, answer, names):
            bag.write(made.topic, made.msgtype, frame.log_time_ns, made.message)
        if placed.camera is not None and not placed.camera_from_tf and not assumed_mount:
            bag.write("/tf_static", TF_MESSAGE, frame.log_time_ns, tf_message([mount_transform(frame, placed.camera, names)]))
            assumed_mount = True
        if placed.robot is not None and not placed.robot_from_tf:
            robot = placed.robot
            rotation = (0.0, 0.0, math.sin(robot.yaw / 2), math.cos(robot.yaw / 2))
            made_tf = transform(frame.stamp, names.map, names.base, (robot.x, robot.y, 0.0), rotation)
            bag.write("/tf", TF_MESSAGE, frame.log_time_ns, tf_message([made_tf]))
        if copy_images:
            bag.write_cdr(chosen, frame.msgtype, frame.log_time_ns, frame.message, image_qos)
        bag.frames += 1
        persons += len(answer.persons)
        if view is not None:
            view.publish(frame.stamp_s, answer)

    # The next frame is detected while the one before is finished (stream.pipeline), as a stream's are.
    stages = TwoStages(detect, finish, pipelined, take_late)
    stages.run(tqdm(read_frames(source, chosen), desc=f"{source.name} {chosen}", unit="frame", disable=not progress))
    return BagRun(bag.frames, persons, chosen, bag.finish())


def mount_transform(frame: BagFrame, camera: CameraModel, names: FrameNames) -> object:
    """The camera's assumed mount (``--camera-height-m``, ``--camera-pitch-rad``) as base ← optical."""
    rotation = Rotation.from_matrix(camera_rotation(camera) @ LEVEL_FROM_OPTICAL).as_quat()
    return transform(frame.stamp, names.base, frame.frame_id, (camera.x_m, camera.y_m, camera.height_m), tuple(np.asarray(rotation)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m facing.service.robots.bag", description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="the bag to read (a ROS 2 bag folder or a ROS 1 .bag)")
    parser.add_argument("out", type=Path, help="the bag to write (a new folder; MCAP)")
    parser.add_argument("--topic", help="the camera topic (Image or CompressedImage); needed where the bag has several")
    add_situation_flags(parser)
    parser.add_argument("--images", action="store_true", help="copy the camera frames into the output bag, so it plays alone")
    parser.add_argument("--foxglove-port", type=int, help="show the answers live on a Foxglove WebSocket server on this port")
    parser.add_argument("--foxglove-record", type=Path, help="record the Foxglove view (images, annotations, scene) to this new MCAP file")
    parser.add_argument("--realtime", action="store_true", help="pace the frames by the bag's stamps, for a live view")
    args = parser.parse_args(argv)
    foxglove = None
    if args.foxglove_port is not None or args.foxglove_record is not None:
        try:
            foxglove = FoxgloveSettings(port=args.foxglove_port, record=args.foxglove_record)
        except ValidationError as exc:
            print(f"facing bag: {validation_message(exc.errors(), 'foxglove')}", file=sys.stderr)
            return 2
    logging.basicConfig(level=logging.INFO, format="facing bag: %(message)s")
    try:
        with terminated_as_interrupt():
            fallbacks = fallbacks_of(args)
            done = run_bag(
                args.source,
                args.out,
                args.topic,
                fallbacks.camera_height_m,
                fallbacks.camera_pitch_rad,
                fallbacks.robot,
                args.images,
                foxglove=foxglove,
                realtime=args.realtime,
                camera_info_topic=args.camera_info_topic,
                names=names_of(args),
                odom_topic=args.odom_topic,
            )
    except REFUSED as exc:
        return refuse("bag", exc)
    except KeyboardInterrupt as exc:
        print(f"facing bag: interrupted: {exc}" if str(exc) else "facing bag: interrupted", file=sys.stderr)
        return 130
    print(f"{done.frames} frames of {done.topic}, {done.persons} persons, written to {done.out}")
    return 0


@contextmanager
def terminated_as_interrupt() -> Iterator[None]:
    """SIGTERM (a container stopped, ``kill``) ends a run as Ctrl-C does: the bag is closed and kept as partial."""

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


if __name__ == "__main__":
    sys.exit(main())
