"""The live ROS 2 node beside the WebSocket stream (``python -m facing.bench --only ros2``): the
same 640×480 JPEGs of vtest.avi at the same rates, sent as a camera driver's ``CompressedImage`` to
``python -m facing.service.robots.ros2`` and over ``WS /v1/stream`` to a real server, each answer's
latency taken from its frame's send to its answer's receipt, on one machine's clock.

The bench is the robot's side of the DDS graph, a participant of its own on loopback only
(``CYCLONEDDS_URI``): it publishes the frames with their ``CameraInfo`` and the camera's mount on
``/tf_static`` (so that people get floor positions, as on a robot), and reads ``/facing/persons``,
matching each answer to its frame by the header stamp, which the node copies from the image. Each
rate gets a node of its own, warmed up on a few frames sent one at a time and stopped with SIGINT,
so that its own count of frames received, answered and replaced is the rate's.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from facing.bench.serving import default_server, percentile, stream_lockstep, stream_run
from facing.service.robots.interfaces import CAMERA_INFO, COMPRESSED, PERSON_ARRAY, TF_MESSAGE, dds_type
from facing.service.robots.qos import LATCHED, RELIABLE, SENSOR_DATA

RATES = (7.0, 15.0)  # frames per second, as the stream benchmark sends them
SECONDS = 10.0  # of frames per rate and transport
WARM_UP = 5  # frames each node and the server answer, one at a time, before a rate is measured
SETTLE_S = 3.0  # after the last frame, how long without a new answer ends a rate's wait
IMAGE_TOPIC = "/front_cam/image_raw/compressed"
INFO_TOPIC = "/front_cam/camera_info"  # image_transport's, beside the base topic
OPTICAL_FRAME = "front_cam_optical_frame"
BASE_FRAME = "base_footprint"
# A 640×480 camera of about 60° across, 1.4 m up on the robot and tilted 0.3 rad down.
INTRINSICS = (554.0, 554.0, 320.0, 240.0)
MOUNT_XYZ = (0.2, -0.1, 1.4)
MOUNT_PITCH_RAD = 0.3
# The same camera for the WebSocket stream, so that both place everyone on the floor: the same work.
STREAM_CAMERA = {
    "fx": INTRINSICS[0], "fy": INTRINSICS[1], "cx": INTRINSICS[2], "cy": INTRINSICS[3],
    "height_m": MOUNT_XYZ[2], "pitch_rad": MOUNT_PITCH_RAD, "x_m": MOUNT_XYZ[0], "y_m": MOUNT_XYZ[1],
}  # fmt: skip
COUNTS = re.compile(r"stopped: (\d+) frames received, (\d+) answered, (\d+) replaced by a newer one, (\d+) failed[^\n]*")


def loopback_config() -> str:
    """A ``CYCLONEDDS_URI`` that keeps discovery and data on the loopback interface: nothing of the
    bench leaves the machine, and a machine with no multicast route runs it."""
    return (
        '<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces>'
        "<AllowMulticast>false</AllowMulticast></General>"
        '<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
        "</Domain></CycloneDDS>"
    )


def dds_env() -> tuple[dict[str, str], int]:
    """The environment of this process's participant and the node's (loopback; Cyclone DDS reads it
    when a process's first participant joins) and a domain of their own, away from a robot's 0."""
    domain = 100 + os.getpid() % 100
    os.environ["CYCLONEDDS_URI"] = loopback_config()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    return dict(os.environ), domain


def stamp_of(nanoseconds: int) -> Any:
    return dds_type("builtin_interfaces/msg/Time")(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def header_of(nanoseconds: int, frame_id: str) -> Any:
    return dds_type("std_msgs/msg/Header")(stamp=stamp_of(nanoseconds), frame_id=frame_id)


def camera_info(nanoseconds: int) -> Any:
    fx, fy, cx, cy = INTRINSICS
    roi = dds_type("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return dds_type(CAMERA_INFO)(
        header=header_of(nanoseconds, OPTICAL_FRAME), height=480, width=640, distortion_model="plumb_bob", d=[0.0] * 5,
        k=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0], r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0], binning_x=0, binning_y=0, roi=roi,
    )  # fmt: skip


def camera_mount(nanoseconds: int) -> Any:
    """``/tf_static``'s base ← optical frame: the camera level, then pitched down (REP-103 axes)."""
    from scipy.spatial.transform import Rotation

    optical_in_level = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # x right, y down, z forward
    rotation = Rotation.from_euler("y", MOUNT_PITCH_RAD).as_matrix() @ optical_in_level
    x, y, z, w = (float(v) for v in Rotation.from_matrix(rotation).as_quat())
    t = dds_type
    moved = t("geometry_msgs/msg/Transform")(
        translation=t("geometry_msgs/msg/Vector3")(x=MOUNT_XYZ[0], y=MOUNT_XYZ[1], z=MOUNT_XYZ[2]),
        rotation=t("geometry_msgs/msg/Quaternion")(x=x, y=y, z=z, w=w),
    )
    mounted = t("geometry_msgs/msg/TransformStamped")(
        header=header_of(nanoseconds, BASE_FRAME), child_frame_id=OPTICAL_FRAME, transform=moved
    )
    return t(TF_MESSAGE)(transforms=[mounted])


class Answers:
    """When each ``/facing/persons`` answer arrived, by its stamp: the reader's listener, called on
    Cyclone DDS's own thread. Apart from the ``Camera`` so that no cycle holds the reader, which
    the garbage collector would then delete at a moment of its own, listener and all."""

    def __init__(self) -> None:
        self.received_ns: dict[int, int] = {}  # answer stamp → wall clock at its arrival
        self.persons: dict[int, tuple[int, int]] = {}  # answer stamp → its persons, and those placed on the floor
        self.arrived = threading.Condition()

    def __call__(self, reader: Any) -> None:
        now = time.time_ns()
        samples = reader.take(N=64)
        with self.arrived:
            for sample in samples:
                if hasattr(sample, "header"):  # not the writer's disposal as a node stops
                    stamp = sample.header.stamp.sec * 1_000_000_000 + sample.header.stamp.nanosec
                    self.received_ns.setdefault(stamp, now)
                    self.persons[stamp] = (len(sample.persons), sum(bool(p.has_pose) for p in sample.persons))
            self.arrived.notify_all()

    def wait_for(self, stamps: Sequence[int], timeout_s: float) -> bool:
        """Until every one of ``stamps`` is answered (True), or ``timeout_s`` passes without a new answer."""
        with self.arrived:
            while not all(s in self.received_ns for s in stamps):
                before = len(self.received_ns)
                self.arrived.wait(timeout_s)
                if len(self.received_ns) == before:
                    return False
        return True


class Camera:
    """The robot's side of the DDS graph, one participant for the whole run: a camera driver, its
    mount, and a subscriber to Facing's persons that notes when each answer arrives."""

    def __init__(self, domain: int) -> None:
        from cyclonedds.core import Listener
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self.answers = Answers()
        p = self.participant = DomainParticipant(domain)
        self.images = DataWriter(p, Topic(p, "rt" + IMAGE_TOPIC, dds_type(COMPRESSED)), qos=SENSOR_DATA.dds())
        self.info = DataWriter(p, Topic(p, "rt" + INFO_TOPIC, dds_type(CAMERA_INFO)), qos=SENSOR_DATA.dds())
        self.tf_static = DataWriter(p, Topic(p, "rt/tf_static", dds_type(TF_MESSAGE)), qos=LATCHED.dds())
        listener = Listener(on_data_available=self.answers)  # type: ignore[no-untyped-call]
        self.persons = DataReader(p, Topic(p, "rt/facing/persons", dds_type(PERSON_ARRAY)), qos=RELIABLE.dds(), listener=listener)

    def close(self) -> None:
        """The listener off before the entities go, so that Cyclone DDS calls nothing freed."""
        self.persons.set_listener(None)

    def warm_up(self, jpegs: Sequence[bytes], timeout_s: float = 120.0) -> None:
        """Once discovery has matched the camera to a new node's reader (a best-effort reader gets
        nothing written before it matched), the mount, then frames one at a time: until one is
        answered (the first one takes the first-call costs), then the rest of ``jpegs``."""
        deadline = time.monotonic() + timeout_s
        while not (self.images.get_matched_subscriptions() and self.persons.get_matched_publications()):
            if time.monotonic() > deadline:
                raise RuntimeError("the ROS 2 node's reader and writer were not discovered")
            time.sleep(0.05)
        self.tf_static.write(camera_mount(time.time_ns()))
        while not self.answers.wait_for([self.publish(jpegs[0])], timeout_s=10.0):  # one lost before the node knew the camera
            if time.monotonic() > deadline:
                raise RuntimeError("the ROS 2 node answered no frame")
        for jpeg in jpegs[1:]:
            self.answers.wait_for([self.publish(jpeg)], timeout_s=30.0)

    def publish(self, jpeg: bytes) -> int:
        """One frame and its ``CameraInfo``, as a driver publishes them: the frame's stamp is the
        wall clock right before its ``write``, which is also when its latency starts."""
        image = dds_type(COMPRESSED)(header=header_of(0, OPTICAL_FRAME), format="jpeg", data=jpeg)
        sent = time.time_ns()
        image.header.stamp = stamp_of(sent)
        self.images.write(image)
        self.info.write(camera_info(sent))
        return sent


ROS2_TRANSPORT = "ROS 2 (CompressedImage → /facing/persons)"
ROS2_ONE_AT_A_TIME = "ROS 2, one frame at a time (FACING_STREAM__PIPELINE=false)"
WEBSOCKET_TRANSPORT = "WebSocket (WS /v1/stream)"


@contextmanager
def node_running(env: dict[str, str], domain: int) -> Iterator[dict[str, Any]]:
    """``python -m facing.service.robots.ros2`` with the default settings, once it logs "ready"; at
    the block's end stopped with SIGINT, and its own counts of frames put in what it yields."""
    command = [sys.executable, "-m", "facing.service.robots.ros2", "--image-topic", IMAGE_TOPIC, "--domain-id", str(domain)]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    lines: list[str] = []
    ready = threading.Event()

    def drain(stream: Any) -> None:  # a full pipe would stop the node mid-frame
        for line in stream:
            lines.append(line)
            if line.strip().endswith("ready"):
                ready.set()

    drainer = threading.Thread(target=drain, args=(process.stderr,), daemon=True)
    drainer.start()
    counts: dict[str, Any] = {}
    try:
        while not ready.wait(0.1):
            if process.poll() is not None:
                drainer.join(5)
                raise RuntimeError(f"the ROS 2 node ended before it was ready: {''.join(lines)}")
        yield counts
        process.send_signal(signal.SIGINT)
        process.wait(timeout=60)
        drainer.join(10)
        found = next((COUNTS.search(line) for line in lines if COUNTS.search(line)), None)
        if process.returncode != 0 or found is None:
            raise RuntimeError(f"the ROS 2 node did not stop cleanly ({process.returncode}): {''.join(lines)}")
        counts.update(zip(("received", "answered", "replaced", "failed"), (int(v) for v in found.groups())))
        counts["line"] = found.group(0)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=30)


def ros2_rate(
    camera: Camera, env: dict[str, str], domain: int, jpegs: list[bytes], fps: float, seconds: float, pipelined: bool = True
) -> dict[str, Any]:
    """One rate through a node of its own: its warm-up frames one at a time, then ``fps × seconds``
    frames on the clock; per frame its milliseconds from ``write`` to its answer's arrival. Not
    ``pipelined``: the node runs its frames one at a time (``FACING_STREAM__PIPELINE=false``)."""
    env = env if pipelined else {**env, "FACING_STREAM__PIPELINE": "false"}
    with node_running(env, domain) as counts:
        before = len(camera.answers.received_ns)
        camera.warm_up(jpegs[:WARM_UP])
        with camera.answers.arrived:
            warm = len(camera.answers.received_ns) - before  # answered one at a time: received and answered, none replaced
        count = int(fps * seconds)
        sent: list[int] = []
        started = time.perf_counter()
        for i in range(count):
            time.sleep(max(0.0, started + i / fps - time.perf_counter()))
            sent.append(camera.publish(jpegs[i % len(jpegs)]))
        camera.answers.wait_for(sent, SETTLE_S)
    with camera.answers.arrived:
        latencies = [(camera.answers.received_ns[s] - s) / 1e6 for s in sent if s in camera.answers.received_ns]
        counted = [camera.answers.persons[s] for s in sent if s in camera.answers.persons]
    persons, placed = sum(n for n, _ in counted), sum(k for _, k in counted)
    return {
        "transport": ROS2_TRANSPORT if pipelined else ROS2_ONE_AT_A_TIME,
        "fps": fps,
        "frames_sent": count,
        "answered": len(latencies),
        "answered_share": round(len(latencies) / count, 3),
        "latency_p50_ms": round(percentile(latencies, 50), 1),
        "latency_p95_ms": round(percentile(latencies, 95), 1),
        "persons_per_answer": round(persons / len(latencies), 2) if latencies else None,
        "placed_share": round(placed / persons, 3) if persons else None,  # of those persons, given a floor pose
        # The node's own line, less the warm-up frames it answered.
        "node_received": counts["received"] - warm,
        "node_answered": counts["answered"] - warm,
        "node_replaced": counts["replaced"],
        "node_failed": counts["failed"],
        "node_log": counts["line"],
    }


def websocket_rate(url: str, jpegs: list[bytes], fps: float, seconds: float) -> dict[str, Any]:
    """The same frames at the same rate over one new stream of a warm server (``stream_run``: the
    stream benchmark's), timed at the client as the ROS 2 frames are, the server's own age beside."""
    run = stream_run(url, jpegs, fps, seconds, {"camera": STREAM_CAMERA})
    latencies = run.latencies_ms()
    ages = [a["age_ms"] for a in run.answers]
    return {
        "transport": WEBSOCKET_TRANSPORT,
        "fps": fps,
        "frames_sent": run.frames_sent,
        "answered": len(run.answers),
        "answered_share": round(len(run.answers) / run.frames_sent, 3),
        "latency_p50_ms": round(percentile(latencies, 50), 1),
        "latency_p95_ms": round(percentile(latencies, 95), 1),
        "server_age_p50_ms": round(percentile(ages, 50), 1),
        "persons_per_answer": round(sum(len(a["persons"]) for a in run.answers) / len(run.answers), 2) if run.answers else None,
        "placed_share": placed_share([p for a in run.answers for p in a["persons"]]),
        "dropped": run.answers[-1].get("dropped") if run.answers else None,
        "errors": len(run.failures),
    }


def placed_share(persons: Sequence[dict[str, Any]]) -> float | None:
    """Of a stream's persons, the share given a floor position."""
    return round(sum(p.get("position") is not None for p in persons) / len(persons), 3) if persons else None


def ratios(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per rate, the node's figures over the stream's."""
    by = {(r["transport"], r["fps"]): r for r in rows}
    made = []
    for fps in dict.fromkeys(r["fps"] for r in rows):
        ros, ws = by.get((ROS2_TRANSPORT, fps)), by.get((WEBSOCKET_TRANSPORT, fps))
        if ros is None or ws is None:
            continue
        made.append(
            {
                "fps": fps,
                "latency_p50 ROS 2 / WebSocket": round(ros["latency_p50_ms"] / ws["latency_p50_ms"], 2) if ws["latency_p50_ms"] else None,
                "answered_share ROS 2 / WebSocket": round(ros["answered_share"] / ws["answered_share"], 2)
                if ws["answered_share"]
                else None,
            }
        )
    return made


def bench_ros2(jpegs: list[bytes], rates: Sequence[float] = RATES, seconds: float = SECONDS) -> dict[str, Any]:
    """Each rate through a fresh node, then over a new stream of one warm server, rate after rate,
    so that drifts of the shared machine's load fall on both alike."""
    env, domain = dds_env()
    rows: list[dict[str, Any]] = []
    camera = Camera(domain)
    try:
        with default_server() as (url, _):
            stream_lockstep(url, jpegs[:WARM_UP])  # the server's first-call costs, as each node's warm-up
            for fps in rates:
                rows.append(ros2_rate(camera, env, domain, jpegs, fps, seconds))
                print(rows[-1])
                rows.append(ros2_rate(camera, env, domain, jpegs, fps, seconds, pipelined=False))
                print(rows[-1])
                rows.append(websocket_rate(url, jpegs, fps, seconds))
                print(rows[-1])
    finally:
        camera.close()
    return {"ros2": rows, "ros2_ratios": ratios(rows), "ros2_seconds": seconds, "ros2_frames": len(jpegs)}
