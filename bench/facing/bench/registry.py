"""Every benchmark of ``python -m facing.bench``, declared once: what it measures, how, and its section.

``BENCHMARKS`` is in the order of ``docs/benchmarks.md``; ``--only`` takes its names, ``--list``
prints them, and the full run measures those with ``full_run``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from facing.bench import (
    confidence,
    eyelevel,
    heads,
    lighter,
    pace,
    precision,
    providers,
    render,
    rereading,
    robot,
    ros2,
    threads,
    tracking,
    variants,
    view,
    view_scenes,
)
from facing.bench.bags import bench_bags
from facing.bench.classifier import classifier_report
from facing.bench.detection import detection_report
from facing.bench.inputs import pets_every, stream_jpegs
from facing.bench.memory import stream_memory
from facing.bench.orientation import bench_orientation
from facing.bench.serving import default_server, rest_report, stream_report
from facing.bench.soak import soak
from facing.model import pets
from facing.service.config.settings import load_settings


class Context:
    """What a benchmark's ``measure`` gets: the parsed arguments, and the inputs benchmarks share,
    each read the first time one asks for it."""

    def __init__(self, args: argparse.Namespace, every: int) -> None:
        self.args = args
        self.every = every  # the PETS frame step; a table measured alone keeps the full run's

    @cached_property
    def pets(self) -> tuple[pets.GroundTruth, dict[int, np.ndarray]]:
        """PETS09-S2L1's ground truth and every ``every``-th frame."""
        return pets_every(self.every)

    @cached_property
    def jpegs(self) -> list[bytes]:
        """The first of those frames as 640×480 JPEGs, what REST and the memory stream send."""
        return stream_jpegs(self.pets[1], (640, 480))


@dataclass(frozen=True)
class Benchmark:
    name: str  # the --only value, and the prefix of its <name>_command and <name>_date
    measures: str  # one line: the CLI's help and --list
    measure: Callable[[Context], dict[str, Any]]  # the report keys it writes
    render: Callable[[Mapping[str, Any]], str]  # its section of docs/benchmarks.md ("" without its records)
    full_run: bool  # measured by a plain ``python -m facing.bench``


def robot_measure(context: Context) -> dict[str, Any]:
    # The robot table is remade on its own; after a full run too, its section says by which command.
    return {"robot": robot.bench_robot(), "robot_command": "python -m facing.bench --only robot", "robot_date": time.strftime("%Y-%m-%d")}


def memory_measure(context: Context) -> dict[str, Any]:
    with default_server() as (url, pid):
        return {"memory": stream_memory(url, pid, context.jpegs, context.args.memory_minutes)}


def soak_measure(context: Context) -> dict[str, Any]:
    with default_server() as (url, pid):
        return {"soak": soak(url, pid, context.jpegs, context.args.soak_minutes)}


def variants_measure(context: Context) -> dict[str, Any]:
    args = context.args
    return {"variants": variants.run(args.mediapipe_python, heavy_landmark_model=args.heavy_landmark_model, face_model=args.face_model)}


def precision_measure(context: Context) -> dict[str, Any]:
    return precision.bench_precision(context.args.variants_out or Path(tempfile.mkdtemp(prefix="facing-variants-")))


BENCHMARKS: tuple[Benchmark, ...] = (
    Benchmark(
        "classifier",
        "the bundled orientation net's latency in ONNX Runtime, one thread, batches of 1, 8 and 32",
        lambda context: classifier_report(),
        render.classifier_section,
        full_run=True,
    ),
    Benchmark(
        "orientation",
        "orientation of the PETS val persons: the net, HOG, MoveNet, the landmarks, the fusions (and MediaPipe)",
        lambda context: {"orientation": bench_orientation(load_settings([]).server.model_path, context.args.mediapipe_python)},
        render.orientation_section,
        full_run=True,
    ),
    Benchmark(
        "variants",
        "the whole eye-level dev set: the default route, issue 24's declared variants, leave one source out",
        variants_measure,
        render.variants_section,
        full_run=True,
    ),
    Benchmark(
        "eyelevel",
        "the eye-level dev set's orientation table: every route on the labelled boxes",
        lambda context: eyelevel.bench_eyelevel(context.args.mediapipe_python),
        render.eyelevel_section,
        full_run=True,
    ),
    Benchmark(
        "eyelevel_train",
        "the landed routes on the eye-level training set (labelled boxes): the baseline a learned head must beat",
        lambda context: eyelevel.bench_training_set(),
        render.eyelevel_train_section,
        full_run=True,
    ),
    Benchmark(
        "heads",
        "issue 37's learned heads and their pools with the route on the eye-level training set, leave one source out (about an hour)",
        lambda context: heads.bench_heads(),
        render.heads_section,
        full_run=False,
    ),
    Benchmark(
        "heads_prior",
        "issue 37's second round: H1 with a uniform class prior (H1w) and its pools against the route, by balanced top-1",
        lambda context: heads.bench_prior_heads(),
        render.heads_prior_section,
        full_run=False,
    ),
    Benchmark(
        "confidence",
        "issue 38's confidence calibrations by leave-one-source-out on the eye-level training set, the chosen one on the dev set once",
        lambda context: confidence.bench_confidence(),
        render.confidence_section,
        full_run=True,
    ),
    Benchmark(
        "view",
        "issue 38's view found from the frame's people (V2) against eye level assumed (V0), chosen on the training sets, then measured",
        lambda context: view.bench_view(),
        render.view_section,
        full_run=True,
    ),
    Benchmark(
        "view_scenes",
        "issue 38's view estimate against known cameras 0.5 to 8 m up: synthetic scenes of anny bodies, their boxes from the meshes",
        lambda context: view_scenes.bench_view_scenes(),
        render.view_scenes_section,
        full_run=True,
    ),
    Benchmark(
        "robot",
        "the robot's settings without boxes: people found, their orientation, a real server's latency",
        robot_measure,
        render.robot_section,
        full_run=True,
    ),
    Benchmark(
        "detection",
        "person detection on PETS09-S2L1 (every --every-th frame) by every detector, beside ACF's",
        lambda context: detection_report(*context.pets, context.every),
        render.detection_section,
        full_run=True,
    ),
    Benchmark(
        "rest",
        "POST /v1/frames on a real server beside the bare pipeline, one client, then 4 and 16",
        lambda context: rest_report(context.jpegs, context.args.requests),
        render.rest_section,
        full_run=True,
    ),
    Benchmark(
        "stream",
        "the WebSocket stream at 640×480, 768×576 and 1280×720, at 7, 15 and 30 fps",
        lambda context: stream_report(context.pets[1], context.args.stream_seconds),
        render.stream_section,
        full_run=True,
    ),
    Benchmark(
        "pace",
        "issue 39: the default stream on vtest.avi at 7, 10 and 15 fps and REST, beside one frame at a time and --preset paper",
        lambda context: pace.bench_pace(),
        render.pace_section,
        full_run=True,
    ),
    Benchmark(
        "rereading",
        "issue 39's R0–R2: which people a stream's frame reads landmarks for, streamed in process on PETS (about five minutes)",
        lambda context: rereading.bench_rereading(),
        render.rereading_section,
        full_run=False,
    ),
    Benchmark(
        "lighter",
        "issue 39's S and L: CenterNet at a smaller input where people are tall, BlazePose lite for small people (--lite-landmark-model)",
        lambda context: lighter.bench_lighter(context.args.lite_landmark_model),
        render.lighter_section,
        full_run=False,
    ),
    Benchmark(
        "ros2",
        "the live ROS 2 node beside the WebSocket stream: 640×480 JPEGs at 7 and 15 fps, send to answer",
        lambda context: ros2.bench_ros2(context.jpegs),
        render.ros2_section,
        full_run=True,
    ),
    Benchmark(
        "bag",
        "the ROS bag command's frames per second on vtest.avi bags, beside the stream's",
        lambda context: {"bag": bench_bags()},
        render.bag_section,
        full_run=False,
    ),
    Benchmark(
        "providers",
        "the default route on each execution provider (with --openvino-python, OpenVINO's too)",
        lambda context: providers.bench_providers(context.args.openvino_python),
        render.providers_section,
        full_run=False,
    ),
    Benchmark(
        "threads",
        "one thread per network call or one per core, on real servers side by side",
        lambda context: threads.bench_threads(),
        render.threads_section,
        full_run=False,
    ),
    Benchmark(
        "precision",
        "fp16 and int8 variants: per call at batch 1 and 3, and the route's accuracy with each",
        precision_measure,
        render.precision_section,
        full_run=False,
    ),
    Benchmark(
        "tracking",
        "every PETS frame as a stream that detects on each: track identity and orientation",
        lambda context: tracking.tracking_report(),
        render.tracking_section,
        full_run=True,
    ),
    Benchmark(
        "memory",
        "a real server's memory over a long 7 fps stream (--memory-minutes)",
        memory_measure,
        render.memory_section,
        full_run=True,
    ),
    Benchmark(
        "soak",
        "three streams and a REST client against one server (--soak-minutes): memory, errors, /healthz",
        soak_measure,
        render.soak_section,
        full_run=True,
    ),
)
