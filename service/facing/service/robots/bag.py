"""``python -m facing.service.robots.bag IN OUT``: a ROS 2 (or ROS 1) bag's camera frames through
Facing, exactly as a stream of them would go (timestamps from the bag, tracks over the frames), into
a new bag of its answers (``bag_output.py`` lists the topics).

    python -m facing.service.robots.bag run.bag facing-run --topic /camera/image_raw
    python -m facing.service.robots.bag run.bag facing-run --camera-height-m 1.2 --camera-pitch-rad 0.1 --robot 2,1,0.5 --images

Every frame is detected whole and every person gets landmarks (a bag is not read against the
clock). The intrinsics come from the bag's ``CameraInfo`` beside the image topic; with the camera's
height (and pitch) too, people get floor positions, and with a robot pose, goals in the map frame.
Settings of the service apply (``FACING_*``). The output bag is closed on every exit, so the frames
written before a failure stay readable.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from rosbags.rosbag2 import StoragePlugin, Writer
from tqdm import tqdm

from facing.core.errors import FacingError, validation_message
from facing.core.geometry import CameraModel
from facing.service.config.settings import SETTINGS_ERRORS, FoxgloveSettings, load_settings, settings_problem
from facing.service.foxglove.view import FoxgloveView
from facing.service.frames.networks import Networks
from facing.service.frames.stream import FrameAnswer, StreamChange, StreamFrames
from facing.service.planning.planner import Pose2D
from facing.service.robots.bag_frames import IMAGE, BagError, BagFrame, camera_intrinsics, chosen_topic_of, read_frames
from facing.service.robots.bag_output import MARKER_ARRAY, PERSON_ARRAY, POSE_ARRAY, POSE_STAMPED, TOPICS, Messages, typestore
from facing.service.robots.camera_bag import image_message

UNHURRIED_BUDGET_MS = 1e9  # a bag is read at its own pace: landmarks for everyone, every frame detected
MAP_FRAME = "map"  # goals and second looks are planned in the map frame (REP-105)


class AnswerBag:
    """The output bag's topics (``bag_output.TOPICS``), and one frame's answers written to them."""

    def __init__(self, writer: Writer, image_topic: str | None) -> None:
        self.writer = writer
        self.store = typestore()
        self.messages = Messages(self.store)
        self.connections = {name: writer.add_connection(name, msgtype, typestore=self.store) for name, msgtype in TOPICS.items()}
        self.images = writer.add_connection(image_topic, IMAGE, typestore=self.store) if image_topic else None

    def put(self, connection: Any, stamp_s: float, message: object, msgtype: str) -> None:
        self.writer.write(connection, int(round(stamp_s * 1e9)), self.store.serialize_cdr(message, msgtype))

    def write(self, frame: BagFrame, answer: FrameAnswer) -> None:
        at, m, topics = frame.stamp_s, self.messages, self.connections
        self.put(topics["/facing/persons"], at, m.persons(at, frame.frame_id, answer.persons), PERSON_ARRAY)
        self.put(topics["/facing/positions"], at, m.positions(at, answer.persons), POSE_ARRAY)
        self.put(topics["/facing/markers"], at, m.markers(at, answer.persons), MARKER_ARRAY)
        nearest = answer.nearest_with_goal()
        if nearest is not None and nearest.seen.goal is not None:
            goal = nearest.seen.goal
            self.put(topics["/facing/goal"], at, m.pose_stamped(at, MAP_FRAME, goal.x, goal.y, goal.yaw), POSE_STAMPED)
            if nearest.seen.second_look is not None:
                look = nearest.seen.second_look
                self.put(topics["/facing/second_look"], at, m.pose_stamped(at, MAP_FRAME, look.x, look.y, look.yaw), POSE_STAMPED)
        if self.images is not None:
            self.put(self.images, at, image_message(frame.image, at, frame.frame_id), IMAGE)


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
class BagRun:
    frames: int
    persons: int
    topic: str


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
) -> BagRun:
    """Read ``source``'s camera topic, write Facing's answers to the new bag ``out`` (MCAP); with
    ``foxglove``, show them on a live Foxglove view (topics ``/facing/bag/…``) or record that view.
    ``realtime`` paces the frames by the bag's stamps, for a live view to be watched. ``networks``:
    models already loaded (the caller's), instead of the ones ``service_args`` make."""
    if out.exists():
        raise BagError(f"{out} exists: the output bag must be a new folder")
    chosen = chosen_topic_of(source, topic)
    loaded = networks or Networks.load(load_settings(service_args or []))
    # After the models: a port or a file is taken only once everything before it has loaded.
    view = None if foxglove is None else FoxgloveView.configured(foxglove)
    try:
        return run_frames(loaded, view, source, out, chosen, camera_height_m, camera_pitch_rad, robot, copy_images, progress, realtime)
    finally:
        if view is not None:
            view.close()


def run_frames(
    networks: Networks,
    foxglove: FoxgloveView | None,
    source: Path,
    out: Path,
    chosen: str,
    camera_height_m: float | None,
    camera_pitch_rad: float,
    robot: Pose2D | None,
    copy_images: bool,
    progress: bool,
    realtime: bool,
) -> BagRun:
    intrinsics = camera_intrinsics(source, chosen)
    camera = None
    if intrinsics is not None and camera_height_m is not None:
        camera = CameraModel(
            fx=intrinsics.fx, fy=intrinsics.fy, cx=intrinsics.cx, cy=intrinsics.cy, height_m=camera_height_m, pitch_rad=camera_pitch_rad
        )
    frames = StreamFrames(networks, UNHURRIED_BUDGET_MS, camera)
    frames.configure(StreamChange(detect_every=1, robot=robot))
    view = None if foxglove is None else foxglove.stream("bag")
    count = persons = 0
    failure: Exception | None = None
    with Writer(out, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        answers = AnswerBag(writer, chosen if copy_images else None)
        try:
            pace = Pace() if realtime else None
            for frame in tqdm(read_frames(source, chosen), desc=f"{source.name} {chosen}", unit="frame", disable=not progress):
                if pace is not None:
                    pace.wait_for(frame.stamp_s)
                answer = frames.process(frame.image, frame.stamp_s)
                answers.write(frame, answer)
                if view is not None:
                    view.publish(frame.stamp_s, answer)
                count, persons = count + 1, persons + len(answer.persons)
        except Exception as exc:  # the bag is closed first, so that the frames written before stay readable
            failure = exc
    if failure is not None:
        raise failure
    return BagRun(count, persons, chosen)


def robot_pose(text: str) -> Pose2D:
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--robot takes x,y,yaw in the map frame (metres, radians), not {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise argparse.ArgumentTypeError(f"--robot takes finite numbers, not {text!r}")
    return Pose2D(x, y, yaw)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m facing.service.robots.bag", description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="the bag to read (a ROS 2 bag folder or a ROS 1 .bag)")
    parser.add_argument("out", type=Path, help="the bag to write (a new folder; MCAP)")
    parser.add_argument("--topic", help="the camera topic (Image or CompressedImage); needed where the bag has several")
    parser.add_argument("--camera-height-m", type=float, help="the camera's height above the floor: floor positions and goals")
    parser.add_argument("--camera-pitch-rad", type=float, default=0.0, help="the camera's downward tilt (positive looks down)")
    parser.add_argument("--robot", type=robot_pose, help="the robot's pose in the map frame, x,y,yaw: goals for each person")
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
    try:
        done = run_bag(
            args.source,
            args.out,
            args.topic,
            args.camera_height_m,
            args.camera_pitch_rad,
            args.robot,
            args.images,
            foxglove=foxglove,
            realtime=args.realtime,
        )
    except SETTINGS_ERRORS as exc:
        print(f"facing bag: bad settings: {settings_problem(exc)}", file=sys.stderr)
        return 2
    except (FacingError, OSError) as exc:
        print(f"facing bag: {exc}", file=sys.stderr)
        return 2
    print(f"{done.frames} frames of {done.topic}, {done.persons} persons, written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
