"""A live Foxglove view of every stream (and of the bag command), and its MCAP recording.

``FoxgloveView`` serves the Foxglove WebSocket protocol (``foxglove-sdk``) where the settings give
it a port, and records the same messages to an MCAP file where they give a path. Each stream gets
its own topics, ``/facing/<stream>/…``:

- ``image`` (``foxglove.CompressedImage``): the frame as the client sent it, JPEG or PNG;
- ``annotations`` (``foxglove.ImageAnnotations``): boxes, arrows where people face, labels;
- ``scene`` (``foxglove.SceneUpdate``): people as arrows on the floor with their trails, goals and
  second looks;
- ``goal`` and ``second_look`` (``foxglove.PoseInFrame``): the nearest person's, in the map's frame;
- ``calibration`` (``foxglove.CameraCalibration``) where the stream has a camera model;

and ``tf`` (``foxglove.FrameTransforms``) carries map → <stream>/base_link → <stream>/camera →
<stream>/camera_optical (``scene.py`` says what each frame is). Messages are built only while someone subscribes
or a recording runs.

Two times, each meaning one thing: every message's ``timestamp`` is the frame's capture time (the
client's header ``timestamp``, a bag's stamp), and its log time — what the WebSocket sends beside it
and the MCAP recording indexes it by — is when the server received the frame, on the wall clock
(``time.time_ns()``). A recording's span is then the span of the run, whatever clock the clients
stamp their frames with. The messages come from pure functions in ``scene.py``, from the stream's plain
answers (``frames.stream.FrameAnswer``), so that the server's streams and the bag command show the same.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections import deque

import cv2
import foxglove
import numpy as np
from foxglove.channels import (
    CameraCalibrationChannel,
    CompressedImageChannel,
    FrameTransformsChannel,
    ImageAnnotationsChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.websocket import WebSocketServer
from numpy.typing import NDArray

from facing.service.config.settings import FoxgloveSettings
from facing.service.foxglove import scene
from facing.service.frames.stream import FrameAnswer, StreamPerson
from facing.service.planning.planner import Pose2D

log = logging.getLogger("facing")
TRAIL_POINTS = 60  # a trail's last floor positions: a few seconds of walking at a stream's rate


def encoded(image: NDArray[np.uint8]) -> bytes:
    """An RGB frame as JPEG, for frames that arrive as pixels (a bag's raw images)."""
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 85])
    if not ok:
        raise ValueError("the frame could not be encoded as JPEG")
    return data.tobytes()


class StreamView:
    """One stream's topics and its people's trails."""

    def __init__(self, context: foxglove.Context, name: str) -> None:
        prefix = f"/facing/{name}"
        self.prefix = prefix
        self.frames = scene.Frames.of_stream(name)
        self.image = CompressedImageChannel(f"{prefix}/image", context=context)
        self.annotations = ImageAnnotationsChannel(f"{prefix}/annotations", context=context)
        self.scene = SceneUpdateChannel(f"{prefix}/scene", context=context)
        self.goal = PoseInFrameChannel(f"{prefix}/goal", context=context)
        self.second_look = PoseInFrameChannel(f"{prefix}/second_look", context=context)
        self.calibration = CameraCalibrationChannel(f"{prefix}/calibration", context=context)
        # Per stream: each stream is its own camera (and robot), with frames of its own under the map.
        self.tf = FrameTransformsChannel(f"{prefix}/tf", context=context)
        self.trails: dict[int, deque[tuple[float, float]]] = {}

    def channels(self) -> list[foxglove.Channel]:
        return [self.image, self.annotations, self.scene, self.goal, self.second_look, self.calibration, self.tf]  # type: ignore[list-item]

    def follow(self, persons: list[StreamPerson], robot: Pose2D | None) -> dict[int, list[tuple[float, float]]]:
        """Each person's trail with this frame's position added; the trails of tracks gone are dropped."""
        alive = {p.track.track_id for p in persons}
        for gone in set(self.trails) - alive:
            del self.trails[gone]
        for p in persons:
            if p.seen.position is not None:
                where = scene.in_map(robot, p.seen.position.x, p.seen.position.y)
                self.trails.setdefault(p.track.track_id, deque(maxlen=TRAIL_POINTS)).append(where)
        return {track: list(points) for track, points in self.trails.items()}

    def publish(self, at_s: float, answer: FrameAnswer, sent: bytes | None = None, received_ns: int | None = None) -> None:
        """One frame's answer on this stream's topics: stamped ``at_s`` (seconds: the frame's capture
        time), logged at ``received_ns`` (wall-clock nanoseconds when the server received the frame;
        now where it is not given). The image goes out as the client ``sent`` it where that is JPEG or
        PNG, else the answer's frame as JPEG."""
        log_time = time.time_ns() if received_ns is None else received_ns
        persons, robot, camera, image = answer.persons, answer.robot, answer.camera, answer.image
        trails = self.follow(persons, robot)
        if self.image.has_sinks():
            kind = None if sent is None else scene.image_format(sent)
            data = sent if sent is not None and kind is not None else encoded(image)
            self.image.log(scene.compressed_image(at_s, data, kind or "jpeg", self.frames), log_time=log_time)
        if self.annotations.has_sinks():
            self.annotations.log(scene.image_annotations(at_s, persons, answer.height), log_time=log_time)
        if self.scene.has_sinks():
            self.scene.log(scene.scene_update(at_s, persons, robot, trails, self.frames), log_time=log_time)
        if self.tf.has_sinks():
            self.tf.log(scene.transforms(at_s, robot, camera, self.frames), log_time=log_time)
        if camera is not None and self.calibration.has_sinks():
            self.calibration.log(scene.calibration(at_s, camera, answer.width, answer.height, self.frames), log_time=log_time)
        nearest = answer.nearest_with_goal()
        if nearest is not None and nearest.seen.goal is not None:
            self.goal.log(scene.pose_in_frame(at_s, nearest.seen.goal.pose, self.frames), log_time=log_time)
            if nearest.seen.second_look is not None:
                self.second_look.log(scene.pose_in_frame(at_s, nearest.seen.second_look, self.frames), log_time=log_time)

    def close(self) -> None:
        for channel in self.channels():
            channel.close()


class FoxgloveView:
    """The Foxglove server and recording, with a context of their own (never the SDK's global one)."""

    def __init__(self, settings: FoxgloveSettings, name: str = "facing") -> None:
        """Serve and record as the settings say; OSError, saying which, where the port or the file cannot be had."""
        self.context = foxglove.Context()
        self.server: WebSocketServer | None = None
        self.recording: foxglove.MCAPWriter | None = None
        try:
            if settings.port is not None:
                self.server = foxglove.start_server(name=name, host=settings.host, port=settings.port, context=self.context)
        except RuntimeError as exc:  # the SDK's FoxgloveError
            raise OSError(f"the Foxglove view cannot listen on {settings.host}:{settings.port}: {exc}") from exc
        try:
            if settings.record is not None:
                self.recording = foxglove.open_mcap(settings.record, context=self.context)
        except RuntimeError as exc:
            self.stop_server()
            raise OSError(f"the Foxglove recording cannot be written to {settings.record}: {exc}") from exc
        self.numbers = itertools.count()
        self.lock = threading.Lock()
        if self.server is not None:
            log.info("Foxglove view on ws://%s:%d", settings.host, self.server.port)
        if self.recording is not None:
            log.info("recording the Foxglove view to %s", settings.record)

    @classmethod
    def configured(cls, settings: FoxgloveSettings, name: str = "facing") -> FoxgloveView | None:
        """The view the settings ask for, or None where they ask for none."""
        return None if settings.port is None and settings.record is None else cls(settings, name)

    @property
    def port(self) -> int | None:
        return None if self.server is None else self.server.port

    def stream(self, name: str | None = None) -> StreamView:
        """The topics of a new stream: ``/facing/<name>``, or ``/facing/stream-N`` numbered from 1."""
        with self.lock:
            return StreamView(self.context, name or f"stream-{next(self.numbers) + 1}")

    def stop_server(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None

    def close(self) -> None:
        """Stop serving and finish the recording, so that the MCAP file is whole."""
        self.stop_server()
        if self.recording is not None:
            self.recording.close()
            self.recording = None
