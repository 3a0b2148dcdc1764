"""Lower precision, measured (``python -m facing.bench --only precision``, issue 27): float16 and
int8 variants of the detector (CenterNet), the landmark model (BlazePose full) and the orientation
net, timed per call at batch 1 and at a frame's batch beside the bundled float32 ones, and the
robot route's accuracy with each int8 variant swapped in, all in one run.

The variants, declared before any was measured:

- ``fp16``: every float weight and activation in float16, inputs and outputs float32
  (``onnxruntime.transformers.float16``). The bundled files already store their weights as
  float16, losslessly, but compute in float32 (``scripts/onnx_fp16.py``).
- ``int8``: ONNX Runtime's static quantization, QDQ, weights int8 per channel, activations uint8,
  ``reduce_range`` (this CPU has AVX2 without VNNI, where ONNX Runtime advises it against
  saturation), MinMax ranges. Its calibration inputs are recorded from the service's own
  preprocessing, running the default route over PETS train frames with every other person painted
  out (the val and reserved persons never reach a network), and, for the net, over synthetic
  renders: never the eye-level dev set.

- ``int8-conv``, declared after ``int8`` was measured (its landmarks lost the route's orientation,
  its detector 8 points of dev-set recall): the same, but only the convolutions and matrix
  products quantized, and the last of them before each output (the heads) left float32.

A variant is faster where it takes at least 5 % fewer milliseconds per call at batch 1 than the
float32 model (``FASTER``: less is this shared machine's noise); only those get the route's
accuracy measured. It would be bundled where it is faster, the route with it is faster too (at
least 5 % fewer milliseconds per dev-set image: the issue's aim is the route's speed, and a
network that costs 1 % of a frame cannot give it), and its answers hold: the same people found
(dev-set recall and PETS precision and recall within 0.5 points) and top-1 on the dev set and on
the PETS val persons within 0.5 points (``GATE_POINTS``); of several, the fastest. The route rule
was declared after the per-call times were known and before any accuracy of the net's variants
was; its first measure, each setup's p50 timed in its own pass, read the net's int8 models as a
6–8 % faster route where the net costs under 1 % of it, so the route's speed is now timed
interleaved with the float32 route's, image by image (``route_speed_up``).
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import onnxruntime as ort
from numpy.typing import NDArray
from onnx import numpy_helper

from facing.bench.providers import per_call_ms, with_free_batch
from facing.bench.robot import accuracy_row, perceiver_for, pets_val_inputs, route_inputs
from facing.core.classifier import OrientationClassifier
from facing.core.onnx_sessions import open_session
from facing.model import pets
from facing.service.config.settings import Settings
from facing.service.frames.networks import detector_for
from facing.service.frames.perceiver import Perceiver
from facing.service.perception.detectors.centernet import DETECTOR as CENTERNET
from facing.service.perception.landmarks import BodyLandmarker

NETWORKS = ("detector", "landmarks", "orientation")
VARIANTS = ("fp32", "fp16", "int8", "int8-conv")
FASTER = 1.05  # the float32 model's ms per call over the variant's, at least
CALIBRATION_FRAMES = 32  # PETS train frames; each brings a detector input and its people's landmark and net inputs
SYNTHETIC_CROPS = 256  # rendered people for the net's ranges, besides the PETS crops
MAX_LANDMARK_FEEDS = 240
FRAME_BATCH = 3  # a frame's people: the eye-level dev set's images hold one to three
GATE_POINTS = 0.5
ROUNDS = 7
ROUTE_IMAGES = 40  # dev-set images for the route's speed-up, each run 3 times with each model
SEED = 27


def bundled_paths() -> dict[str, Path]:
    settings = Settings()
    return {
        "detector": settings.detectors.own(CENTERNET).model_path,
        "landmarks": settings.landmarks.model_path,
        "orientation": settings.server.model_path,
    }


def float32_weights(model: onnx.ModelProto) -> onnx.ModelProto:
    """The model with each float16-stored weight and its Cast (``scripts/onnx_fp16.py``) turned back into
    one float32 weight under the Cast's output name: what the quantizer and the float16 converter
    need to see as weights."""
    graph = model.graph
    weights = {w.name: w for w in graph.initializer}
    kept = []
    for node in graph.node:
        source = weights.get(node.input[0]) if node.op_type == "Cast" and len(node.input) == 1 else None
        if source is not None and source.data_type == onnx.TensorProto.FLOAT16:
            graph.initializer.remove(source)
            del weights[source.name]
            graph.initializer.append(numpy_helper.from_array(numpy_helper.to_array(source).astype(np.float32), node.output[0]))
            continue
        kept.append(node)
    del graph.node[:]
    graph.node.extend(kept)
    return model


class Recording:
    """A session that keeps a copy of every input it is given, and otherwise is the session."""

    def __init__(self, session: ort.InferenceSession) -> None:
        self.session = session
        self.feeds: list[dict[str, NDArray[Any]]] = []

    def run(self, output_names: Any, feed: dict[str, NDArray[Any]], *args: Any) -> Any:
        self.feeds.append({name: np.array(value) for name, value in feed.items()})
        return self.session.run(output_names, feed, *args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.session, name)


def painted_train_frames(count: int = CALIBRATION_FRAMES) -> list[NDArray[np.uint8]]:
    """``count`` PETS frames spread over the train persons' labels, every person who is not a train
    person painted over with the frame's mean colour (their box grown by a tenth each side)."""
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    train = pets.split_labels(pets.load_labels(), "train")
    numbers = np.unique(train.frame)
    chosen = {int(n) for n in numbers[np.linspace(0, len(numbers) - 1, count).astype(int)]}
    frames = pets.read_frames(pets.default_video_path(), chosen)
    painted = []
    for number in sorted(chosen):
        frame = frames[number].copy()
        height, width = frame.shape[:2]
        fill = frame.reshape(-1, 3).mean(axis=0).astype(np.uint8)
        others = (gt.frame == number) & ~np.isin(gt.person, pets.TRAIN_PERSONS)
        for x, y, w, h in gt.box[others]:
            left, top = max(int(x - w / 10), 0), max(int(y - h / 10), 0)
            right, bottom = min(int(x + w * 1.1) + 1, width), min(int(y + h * 1.1) + 1, height)
            frame[top:bottom, left:right] = fill
        painted.append(frame)
    return painted


def synthetic_crops(classifier: OrientationClassifier, count: int = SYNTHETIC_CROPS) -> NDArray[np.uint8]:
    from facing.model.synth.generate import generate  # renders with moderngl: only where the net's ranges are made

    crops, _ = generate(count, SEED, classifier.config)
    return crops.images


def calibration_feeds(synthetic: int = SYNTHETIC_CROPS, frames: int = CALIBRATION_FRAMES) -> dict[str, list[dict[str, NDArray[Any]]]]:
    """Per network, the inputs the default route gives it on the calibration frames (and renders)."""
    settings = Settings()
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    detector = detector_for(settings, "centernet")
    network: Any = getattr(detector, "inner", detector)  # the frame-size limit's wrapper holds the detector
    landmarker = BodyLandmarker.load(settings.landmarks.model_path, settings.server.onnx())
    recorders = {
        "detector": Recording(network.session),
        "landmarks": Recording(landmarker.session),
        "orientation": Recording(classifier.session),
    }
    network.session, landmarker.session, classifier.session = recorders["detector"], recorders["landmarks"], recorders["orientation"]
    perceiver = Perceiver.configured(settings.landmarks, settings.planner.robot_radius_m, classifier, detector, landmarker)
    for frame in painted_train_frames(frames):
        perceiver.perceive(frame)
    if synthetic:
        classifier.classify(synthetic_crops(classifier, synthetic))
    rng = np.random.default_rng(SEED)
    landmark_feeds = recorders["landmarks"].feeds
    if len(landmark_feeds) > MAX_LANDMARK_FEEDS:
        landmark_feeds = [landmark_feeds[i] for i in sorted(rng.choice(len(landmark_feeds), MAX_LANDMARK_FEEDS, replace=False))]
    return {"detector": recorders["detector"].feeds, "landmarks": landmark_feeds, "orientation": recorders["orientation"].feeds}


class FeedReader:
    """ONNX Runtime's calibration reader over recorded inputs."""

    def __init__(self, feeds: list[dict[str, NDArray[Any]]]) -> None:
        self.feeds: Iterator[dict[str, NDArray[Any]]] = iter(feeds)

    def get_next(self) -> dict[str, NDArray[Any]] | None:
        return next(self.feeds, None)


def with_metadata(model: onnx.ModelProto, source: onnx.ModelProto) -> onnx.ModelProto:
    """``model`` carrying ``source``'s metadata (the net's model config lives there)."""
    del model.metadata_props[:]
    model.metadata_props.extend(source.metadata_props)
    return model


PRODUCTS = ("Conv", "MatMul", "Gemm")


def heads(model: onnx.ModelProto) -> list[str]:
    """The last convolution or matrix product before each of the graph's outputs, by node name."""
    producer = {output: node for node in model.graph.node for output in node.output}
    found: list[str] = []
    for output in model.graph.output:
        waiting, seen = [output.name], set()
        while waiting:
            node = producer.get(waiting.pop())
            if node is None or node.name in seen:
                continue
            seen.add(node.name)
            if node.op_type in PRODUCTS:
                found.append(node.name)
            else:
                waiting += list(node.input)
    return sorted(set(found))


def int8_variant(source: Path, destination: Path, feeds: list[dict[str, NDArray[Any]]], conv_only: bool = False) -> Path:
    """The static int8 model of ``source``; with ``conv_only`` the ``int8-conv`` one (module docstring)."""
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static

    original = onnx.load(str(source))
    with tempfile.TemporaryDirectory() as work:
        unfolded = Path(work) / "float32.onnx"
        float32 = float32_weights(onnx.load(str(source)))
        for index, node in enumerate(float32.graph.node):
            node.name = node.name or f"{node.op_type}_{index}"  # the heads are excluded by name
        onnx.save(float32, str(unfolded))
        quantize_static(
            str(unfolded),
            str(destination),
            FeedReader(feeds),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            reduce_range=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=CalibrationMethod.MinMax,
            op_types_to_quantize=list(PRODUCTS) if conv_only else None,
            nodes_to_exclude=heads(float32) if conv_only else None,
            extra_options={"CalibTensorRangeSymmetric": False},
        )
    onnx.save(with_metadata(onnx.load(str(destination)), original), str(destination))
    return destination


def fp16_variant(source: Path, destination: Path) -> Path:
    from onnxruntime.transformers.float16 import convert_float_to_float16

    original = onnx.load(str(source))
    halved = convert_float_to_float16(float32_weights(onnx.load(str(source))), keep_io_types=True)
    onnx.save(with_metadata(halved, original), str(destination))
    return destination


def make_variants(out: Path, feeds: dict[str, list[dict[str, NDArray[Any]]]]) -> dict[str, dict[str, Path]]:
    """Per network, its variants' files: the bundled one as ``fp32`` and the others written to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    made: dict[str, dict[str, Path]] = {}
    for network, path in bundled_paths().items():
        made[network] = {
            "fp32": path,
            "fp16": fp16_variant(path, out / f"{path.stem}-fp16.onnx"),
            "int8": int8_variant(path, out / f"{path.stem}-int8.onnx", feeds[network]),
            "int8-conv": int8_variant(path, out / f"{path.stem}-int8-conv.onnx", feeds[network], conv_only=True),
        }
    return made


def batched(feed: dict[str, NDArray[Any]], size: int) -> dict[str, NDArray[Any]]:
    return {name: np.repeat(value[:1], size, axis=0) for name, value in feed.items()}


def free_batch_file(path: Path) -> Path:
    """A copy of ``path`` beside it whose batch dimension (fixed at 1 by its conversion) is free."""
    free = Path(tempfile.gettempdir()) / f"{path.stem}-{path.stat().st_size}-free-batch.onnx"
    free.write_bytes(with_free_batch(path))
    return free


def interleaved_ms(calls: dict[str, Callable[[], Any]], rounds: int = ROUNDS, per_round: int = 10) -> dict[str, float]:
    """Milliseconds per call of each, the median over ``rounds`` in which each runs ``per_round``
    times in turn: the machine's load falls on all alike."""
    times: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            times[name].append(per_call_ms(call, per_round))
    return {name: float(np.median(found)) for name, found in times.items()}


def speed_rows(paths: dict[str, dict[str, Path]], feeds: dict[str, list[dict[str, NDArray[Any]]]]) -> list[dict[str, Any]]:
    """Per network and variant, milliseconds per call at batch 1 and at a frame's batch
    (``FRAME_BATCH`` people; the detector sees a frame at a time), with the server's session options,
    on a calibration input, the variants interleaved; ``same_answers_batched``: each item of the
    batch is answered exactly as it is alone."""
    options = Settings().server.onnx()
    rows = []
    for network, variants in paths.items():
        one = batched(feeds[network][len(feeds[network]) // 2], 1)
        many = batched(one, FRAME_BATCH)
        sessions = {variant: open_session(path, options) for variant, path in variants.items()}
        alone = interleaved_ms({variant: partial(session.run, None, one) for variant, session in sessions.items()})
        together: dict[str, float] = {}
        if network != "detector":
            free = {v: s if network == "orientation" else open_session(free_batch_file(variants[v]), options) for v, s in sessions.items()}
            together = interleaved_ms({variant: partial(session.run, None, many) for variant, session in free.items()})
        for variant, path in variants.items():
            row: dict[str, Any] = {
                "network": network,
                "variant": variant,
                "file_mb": round(path.stat().st_size / 1e6, 2),
                "batch_1_ms": round(alone[variant], 2),
            }
            if together:
                row[f"batch_{FRAME_BATCH}_ms"] = round(together[variant], 2)
                row[f"batch_{FRAME_BATCH}_ms_per_item"] = round(together[variant] / FRAME_BATCH, 2)
                single, batch = sessions[variant].run(None, one), free[variant].run(None, many)
                row["same_answers_batched"] = all(np.array_equal(t[i], a[0]) for a, t in zip(single, batch) for i in range(FRAME_BATCH))
            rows.append(row)
    return rows


SETTING: dict[str, Callable[[Path], dict[str, Any]]] = {
    "detector": lambda p: {"detectors": {"centernet": {"model_path": p}}},
    "landmarks": lambda p: {"landmarks": {"model_path": p}},
    "orientation": lambda p: {"server": {"model_path": p}},
}


def speed_up(speed: list[dict[str, Any]], network: str, variant: str) -> float:
    timed = {r["variant"]: r["batch_1_ms"] for r in speed if r["network"] == network}
    return float(timed["fp32"] / timed[variant])


def accuracy_setups(paths: dict[str, dict[str, Path]], speed: list[dict[str, Any]]) -> dict[str, tuple[str, dict[str, Any]]]:
    """The default route with the bundled models, and with each variant that is faster (``FASTER``) swapped in alone."""
    setups: dict[str, tuple[str, dict[str, Any]]] = {"fp32": ("the default route, the bundled float32 models", {})}
    for network in NETWORKS:
        for variant in VARIANTS[1:]:
            if speed_up(speed, network, variant) >= FASTER:
                setups[f"{network}-{variant}"] = (f"the default route, {network} {variant}", SETTING[network](paths[network][variant]))
    return setups


def route_speed_up(reference: Perceiver, other: Perceiver, images: list[NDArray[np.uint8]], rounds: int = 3) -> float:
    """The default route's ms per image over ``other``'s, the two run image by image in turn over
    ``images`` ``rounds`` times (medians): a ratio the machine's load cannot bend."""
    reference.perceive(images[0]), other.perceive(images[0])  # warm up
    times: dict[int, list[float]] = {0: [], 1: []}
    for _ in range(rounds):
        for image in images:
            for which, perceiver in enumerate((reference, other)):
                started = time.perf_counter()
                perceiver.perceive(image)
                times[which].append(time.perf_counter() - started)
    return round(float(np.median(times[0]) / np.median(times[1])), 3)


def accuracy_rows(paths: dict[str, dict[str, Path]], speed: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The robot bench's dev-set and PETS rows, and its PETS val rows, for each setup."""
    route, val = route_inputs(), pets_val_inputs()
    persons, images = route[0], route[1]
    rows = []
    reference = perceiver_for({})
    timed = [images[name] for name in list(dict.fromkeys(persons.image))[:ROUTE_IMAGES]]
    for name, setup in accuracy_setups(paths, speed).items():
        perceiver = perceiver_for(setup[1])
        row = accuracy_row(name, setup, perceiver, route, val)
        row["route_speed_up"] = route_speed_up(reference, perceiver, timed)
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


GATED = (
    "dev_recall",
    "pets_precision",
    "pets_recall",
    "top1_of_found",
    "pets_val_top1_of_found_eye_level",
    "pets_val_top1_of_found_camera_given",
)


def holds(row: dict[str, Any], reference: dict[str, Any]) -> bool:
    """Whether every gated figure of ``row`` is within ``GATE_POINTS`` points of the reference's."""
    return all(abs(row[key] - reference[key]) * 100 <= GATE_POINTS + 1e-9 for key in GATED)


def verdicts(speed: list[dict[str, Any]], accuracy: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per network and variant: faster, its answers held, and whether it is bundled; the decision, computed."""
    reference = next(r for r in accuracy if r["settings"] == "fp32")
    measured = {r["settings"]: r for r in accuracy}
    found = []
    for network in NETWORKS:
        rows: list[dict[str, Any]] = []
        for variant in VARIANTS[1:]:
            gain = speed_up(speed, network, variant)
            row = measured.get(f"{network}-{variant}")
            rows.append(
                {
                    "network": network,
                    "variant": variant,
                    "speed_up": round(gain, 2),
                    "faster": gain >= FASTER,
                    "route_speed_up": None if row is None else row["route_speed_up"],
                    "answers_hold": None if row is None else holds(row, reference),
                    "worst_gated_shift_points": None if row is None else round(max(abs(row[k] - reference[k]) * 100 for k in GATED), 2),
                }
            )
        passing = [r for r in rows if r["faster"] and r["answers_hold"] and r["route_speed_up"] >= FASTER]
        best = max(passing, key=lambda r: r["speed_up"])["variant"] if passing else None
        found += [{**r, "bundle": r["variant"] == best} for r in rows]
    return found


def bench_precision(out: Path) -> dict[str, Any]:
    feeds = calibration_feeds()
    paths = make_variants(out, feeds)
    speed = speed_rows(paths, feeds)
    for row in speed:
        print(json.dumps(row), flush=True)
    accuracy = accuracy_rows(paths, speed)
    calibration = {network: len(found) for network, found in feeds.items()}
    return {
        "precision_speed": speed,
        "precision_accuracy": accuracy,
        "precision_verdicts": verdicts(speed, accuracy),
        "precision_calibration": calibration,
    }
