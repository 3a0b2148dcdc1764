"""``python -m facing.bench``: detection, tracking, REST, stream and memory numbers on vtest.avi, side by side.

    python -m facing.bench                          # every 4th frame for detection, a 10-minute memory stream: ~20 minutes
    python -m facing.bench --every 1                # detection on all 795 frames
    python -m facing.bench --memory-minutes 1       # a quicker run
    python -m facing.bench --only eyelevel          # the eye-level dev set's orientation table alone
    python -m facing.bench --only robot             # the robot's settings without boxes: people found, latency
    python -m facing.bench --only detection         # the PETS detection table alone (every detector)
    python -m facing.bench --only orientation       # the PETS val persons' orientation table alone
    python -m facing.bench --only orientation --only eyelevel   # both orientation tables, from one run
    python -m facing.bench --only variants          # the whole eye-level dev set: the default route, issue 24's variants, LOSO
    python -m facing.bench --only tracking          # every PETS frame as a stream: identity and orientation of the tracks
    python -m facing.bench --only bag               # the ROS bag command's frames per second on a vtest.avi bag
    python -m facing.bench --only precision         # fp16 and int8 variants: per call at batch 1 and 3, the route's accuracy
    python -m facing.bench --only threads           # one thread per network call or one per core, on real servers side by side

Writes ``docs/benchmarks.md`` and ``docs/benchmarks.json`` with the machine's details. The
server runs as a real ``python -m facing.service`` on loopback, and the bare pipeline runs in this
process on the same frames in the same run, so the service's overhead is a ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import cv2
import httpx
import numpy as np

from facing.bench import eyelevel, precision, providers, robot, threads, tracking, variants
from facing.bench.bags import bench_bags
from facing.bench.box_calibration import detection_f1
from facing.bench.memory import stream_memory
from facing.bench.orientation import bench_orientation
from facing.bench.report import and_list, made_by, table
from facing.bench.serving import bench_stream, percentile, start_server
from facing.core.classifier import OrientationClassifier
from facing.model import pets
from facing.service.config.settings import load_settings
from facing.service.frames.networks import detector_for, detectors_for
from facing.service.frames.perceiver import Perceiver
from facing.service.perception.imaging import decode_image

REPO = Path(__file__).resolve().parents[3]


def machine() -> dict[str, Any]:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }


def bench_detection(frames: dict[int, np.ndarray], gt: pets.GroundTruth, data_dir: Path) -> list[dict[str, Any]]:
    truth = [gt.box[gt.frame == f] for f in sorted(frames)]
    rows = []
    detectors = detectors_for(load_settings([]))
    # MoveNet's default 256 px input is for a robot's close views; PETS's small people want 512.
    detectors["movenet (--detectors.movenet.size 512)"] = detector_for(
        load_settings([]).changed({"detectors": {"movenet": {"size": 512}}}), "movenet"
    )
    # The same boxes; what finding every person's keypoints again on their own crop costs.
    refining = load_settings([]).changed({"detectors": {"movenet": {"size": 512, "refine_people": 6}}})
    detectors["movenet (--detectors.movenet.size 512 --detectors.movenet.refine-people 6)"] = detector_for(refining, "movenet")
    for name, detector in detectors.items():
        found, started = [], time.perf_counter()
        for f in sorted(frames):
            found.append(detector.detect(frames[f]).boxes)
        ms = (time.perf_counter() - started) * 1000 / len(frames)
        rows.append({"detector": name, **detection_f1(found, truth), "ms_per_frame": round(ms, 1)})
    acf = np.loadtxt(data_dir / "det_acf.txt", delimiter=",", ndmin=2)
    acf = acf[acf[:, 6] >= 32.65]
    found = [acf[acf[:, 0] == f, 2:6] for f in sorted(frames)]
    rows.append({"detector": "ACF (public detections, score ≥ 32.65)", **detection_f1(found, truth), "ms_per_frame": None})
    return rows


def bench_classifier(model_path: Path, repeats: int = 200) -> list[dict[str, Any]]:
    """ONNX Runtime latency and throughput of the bundled net on random crops, one thread."""
    classifier = OrientationClassifier.load(model_path)
    size = classifier.config.input_size
    rng = np.random.default_rng(0)
    rows = []
    for batch in (1, 8, 32):
        crops = rng.integers(0, 256, (batch, size, size, 3), dtype=np.uint8)
        for _ in range(20):
            classifier.classify(crops)
        times = []
        for _ in range(repeats):
            started = time.perf_counter()
            classifier.classify(crops)
            times.append((time.perf_counter() - started) * 1000)
        p50 = percentile(times, 50)
        rows.append(
            {
                "batch": batch,
                "p50_ms": round(p50, 3),
                "p99_ms": round(percentile(times, 99), 3),
                "ms_per_crop": round(p50 / batch, 3),
                "crops_per_s": round(1000 * batch / p50),
            }
        )
    return rows


def bench_rest(url: str, jpegs: list[bytes], requests: int) -> list[dict[str, Any]]:
    """The bare pipeline and one REST client, interleaved call by call (so drifts in the shared
    machine's load fall on both alike), then REST at concurrency 4 and 16."""
    settings = load_settings([])
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    perceiver = Perceiver.configured(settings.landmarks, settings.planner.robot_radius_m, classifier, detector_for(settings))
    bare: list[float] = []
    served: list[float] = []
    rows: list[dict[str, Any]] = []
    with httpx.Client(base_url=url, timeout=60) as client:

        def post(i: int) -> float:
            started = time.perf_counter()
            response = client.post("/v1/frames", content=jpegs[i % len(jpegs)], headers={"Content-Type": "image/jpeg"})
            response.raise_for_status()
            return (time.perf_counter() - started) * 1000

        for i in range(requests):
            started = time.perf_counter()
            perceiver.perceive(decode_image(jpegs[i % len(jpegs)], settings.limits.max_pixels))
            bare.append((time.perf_counter() - started) * 1000)
            served.append(post(i))
        for what, times in (("bare pipeline (decode + detect + classify, in process)", bare), ("POST /v1/frames over loopback", served)):
            rows.append(
                {
                    "what": what,
                    "concurrency": 1,
                    "p50_ms": round(percentile(times, 50), 1),
                    "p99_ms": round(percentile(times, 99), 1),
                    "rps": round(1000 / statistics.mean(times), 2),
                }
            )
        for concurrency in (4, 16):
            latencies: list[float] = []
            started = time.perf_counter()
            with ThreadPoolExecutor(concurrency) as pool:
                latencies = list(pool.map(post, range(requests)))
            wall = time.perf_counter() - started
            rows.append(
                {
                    "what": "POST /v1/frames over loopback",
                    "concurrency": concurrency,
                    "p50_ms": round(percentile(latencies, 50), 1),
                    "p99_ms": round(percentile(latencies, 99), 1),
                    "rps": round(requests / wall, 2),
                }
            )
    rows[1]["overhead_vs_bare_p50"] = round(float(rows[1]["p50_ms"]) / float(rows[0]["p50_ms"]) - 1, 3)
    return rows


STREAM_SIZES = [(640, 480), (768, 576), (1280, 720)]  # a robot's usual camera, vtest.avi's native size, HD


def stream_jpegs(frames: dict[int, np.ndarray], size: tuple[int, int], count: int = 40) -> list[bytes]:
    """``count`` consecutive frames at ``size`` (w, h) as JPEG; at the native size, as recorded."""
    chosen = [frames[f] for f in sorted(frames)[:count]]
    resized = [f if f.shape[1::-1] == size else cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in chosen]
    return [cv2.imencode(".jpg", cv2.cvtColor(f, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes() for f in resized]


def bench_streams(url: str, frames: dict[int, np.ndarray], seconds: float) -> list[dict[str, Any]]:
    """The stream at each size and frame rate, one after another on one server."""
    rows = []
    for size in STREAM_SIZES:
        jpegs = stream_jpegs(frames, size)
        for fps in (7.0, 15.0, 30.0):
            rows.append(bench_stream(url, jpegs, fps, seconds, size))
            print(json.dumps(rows[-1]))
    return rows


def targets(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Each target of the streaming and benchmark issues beside what this run measured."""
    rest = {(r["what"].split(" ")[0], r["concurrency"]): r for r in report["rest"]}
    served, bare = rest[("POST", 1)], rest[("bare", 1)]
    stream = {s["fps"]: s for s in report["stream"] if s.get("resolution", "640×480") == "640×480"}
    default = report["detection"][0]
    rows = [
        ("REST p50, one client", "≤ 60 ms", f"{served['p50_ms']} ms", served["p50_ms"] <= 60),
        ("REST p99, one client", "≤ 100 ms", f"{served['p99_ms']} ms", served["p99_ms"] <= 100),
        (
            "service overhead over the bare pipeline (p50)",
            "≤ 15 %",
            f"{served['p50_ms'] / bare['p50_ms'] - 1:.1%}",
            served["p50_ms"] / bare["p50_ms"] - 1 <= 0.15,
        ),
        (
            "stream at 7 fps: every frame answered",
            "all",
            f"{stream[7.0]['answered']} of {stream[7.0]['frames_sent']}",
            stream[7.0]["dropped"] == 0,
        ),
        ("stream at 7 fps: p95 age", "≤ 120 ms", f"{stream[7.0]['age_p95_ms']} ms", stream[7.0]["age_p95_ms"] <= 120),
        ("stream at 30 fps: p95 age", "≤ 150 ms", f"{stream[30.0]['age_p95_ms']} ms", stream[30.0]["age_p95_ms"] <= 150),
    ]
    for row in report["stream"]:
        if row.get("resolution", "640×480") != "640×480" and row["fps"] == 7.0:
            rows.append(
                (
                    f"stream at {row['resolution']}, 7 fps: every frame answered, no error",
                    "all",
                    f"{row['answered']} of {row['frames_sent']}, {row['errors']} errors",
                    row["dropped"] == 0 and row["errors"] == 0,
                )
            )
    rows += [
        (f"detection F1, default detector ({default['detector']})", "≥ 0.85", str(default["f1"]), default["f1"] >= 0.85),
    ]
    peer = next((r for r in report.get("orientation", []) if r["method"].startswith("MediaPipe")), None)
    if peer is not None:
        cnn = report["orientation"][0]
        rows.append(
            (
                "CNN per person against MediaPipe's",
                "≥ 50× faster",
                f"{cnn['times faster than MediaPipe']}×",
                cnn["times faster than MediaPipe"] >= 50,
            )
        )
        for measure, better in (("top-1", max), ("within one class", max), ("MAE continuous (°)", min)):
            rows.append(
                (
                    f"CNN's {measure} against MediaPipe's",
                    "equal or better",
                    f"{cnn[measure]} against {peer[measure]}",
                    better(cnn[measure], peer[measure]) == cnn[measure],
                )
            )
    if "memory" in report:
        slope = report["memory"]["slope_after_warm_up_mib_per_min"]
        rows.append(("server memory over the long stream", "flat", f"{slope:+.2f} MiB/min after warm-up", abs(slope) < 1.0))
    return [{"target": t, "wanted": w, "measured": m, "met": "yes" if ok else "**no**"} for t, w, m, ok in rows]


def stream_note(rows: list[dict[str, Any]]) -> str:
    """What this run's stream table shows of strips, from its rows."""
    stripped = [f"{r['resolution']} at {r['fps']:g} fps ({r['strips_share']:.0%} of answers)" for r in rows if r.get("strips_share")]
    if not stripped:
        return "No stream in this run needed strips: every frame was detected whole or carried by its tracks."
    return (
        "Where a whole frame's detection costs more than half the budget, the stream detects in strips and carries the"
        f" tracks elsewhere on their predicted boxes; in this run it did so at {and_list(stripped)}."
    )


def rest_of_providers(report: dict[str, Any]) -> str:
    if not report.get("providers_rest"):
        return ""
    return f"""
On real servers, the CPU build's and the OpenVINO build's side by side, requests interleaved:

{table(report["providers_rest"])}
"""


def providers_section(report: dict[str, Any]) -> str:
    """Execution providers side by side."""
    if not report.get("providers"):
        return ""
    return f"""## Execution providers: the default route on each

{made_by(report, "providers")}The default route (CenterNet, the net, landmarks for everyone) over 40 vtest.avi frames at
640 × 480, each provider in one process with its ONNX Runtime build, interleaved frame by frame;
`same_people`, `same_class` and `theta_shift` compare each provider's answers with the CPU
provider's of the same build (`python -m facing.bench.providers`). No NVIDIA GPU was at hand:
the cuda and tensorrt providers are untested here.

{table(report["providers"])}
{rest_of_providers(report)}
"""


def bag_section(report: dict[str, Any]) -> str:
    """The bag command's speed beside the stream's, where this report has it."""
    if not report.get("bag"):
        return ""
    stream = next((r for r in report.get("stream", []) if r.get("resolution") == "768×576" and r.get("fps") == 30.0), None)
    beside = (
        f" In the stream table's run, the stream at 768×576 sent at 30 fps answered {stream['answered']} of {stream['frames_sent']} frames."
        if stream
        else ""
    )
    return f"""## ROS bags: the bag command's frames per second, beside the stream's

{made_by(report, "bag")}`bag` rows: `python -m facing.service.robots.bag` on bags of vtest.avi frames, in process, every
frame detected whole and every person given landmarks (a bag is not read against the clock).
`stream` rows: the same frames through a real server's `WS /v1/stream`, each sent once the one
before is answered.{beside}

{table(report["bag"])}

"""


def markdown(report: dict[str, Any]) -> str:
    m = report["machine"]
    return f"""# Benchmarks

Made by `{report["command"]}` on {report["date"]}: Python {m["python"]}, {m["cpus"]} CPUs ({m["processor"]}),
{m["platform"]}. These machines are shared, so read the numbers as ratios within this run.

## Against the targets (issues 4 and 7)

{table(targets(report))}

## The orientation net in ONNX Runtime (bundled model{", test-time mirroring inside" if report.get("model", {}).get("test_time_mirror", True) else ""}, one thread, random crops)

{table(report.get("classifier", []))}

## Orientation on the PETS val persons ({", ".join(map(str, pets.VAL_PERSONS))}), side by side

{made_by(report, "orientation", paragraph=True)}{table(report.get("orientation", []))}

{variants.markdown(report)}{eyelevel.markdown(report)}{robot.markdown(report)}## Person detection on PETS09-S2L1 ({"all" if report["every"] == 1 else f"every {report['every']}th frame,"} {report["frames"]} frames, IoU ≥ 0.5 against all ground-truth boxes)

{made_by(report, "detection", paragraph=True)}{table(report["detection"])}

## REST: a 640×480 JPEG of vtest.avi with several people, {report.get("rest_route", "the default settings of the run (HOG and the net alone until 2026-12-21)")}

{table(report["rest"])}

## Stream: vtest.avi frames replayed over the WebSocket (JPEG at each size, default settings)

{made_by(report, "stream")}{stream_note(report["stream"])} `rate_limited` counts frames
refused above the stream's rate limit; `errors` counts every other error answer.

{table(report["stream"])}

{bag_section(report)}{providers_section(report)}{threads.section(report)}{precision.section(report)}## Tracking: all {report["tracking_frames"]} frames as a stream that detects on each, in process

{made_by(report, "tracking", paragraph=True)}Track identity against every ground-truth person (`motmetrics`, IoU ≥ 0.5):

{table([report["tracking"]["identity"]])}

Orientation of the tracked val persons (3, 11, 19) against their labels. The PETS labels themselves
come from the walking direction on the ground plane, so the fused row measures the tracker's
heading against the ground truth's heading, not the classifier; the single-frame row is the
honest measure of the net.

{table(report["tracking"]["orientation"])}

## Memory of the server over a long stream (7 fps, 640×480 JPEG; samples every 5 s)

{table([report["memory"]])}
"""


def tracking_report() -> dict[str, Any]:
    """Every PETS frame as a stream that detects on each, with the default settings: identity and orientation."""
    settings = load_settings([])
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    all_frames = pets.read_frames(pets.default_video_path(), set(range(1, int(gt.frame.max()) + 1)))
    tracked = tracking.replay(
        all_frames, Perceiver.configured(settings.landmarks, settings.planner.robot_radius_m, classifier, detector_for(settings))
    )
    return {
        "tracking_frames": len(tracked),
        "tracking": {
            "identity": tracking.identity_metrics(tracked, gt),
            "orientation": tracking.orientation_of_tracked(tracked, pets.split_labels(pets.load_labels(), "val")),
        },
    }


def pets_every(every: int) -> tuple[pets.GroundTruth, dict[int, np.ndarray]]:
    """PETS09-S2L1's ground truth and every ``every``-th frame of its video."""
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    return gt, pets.read_frames(pets.default_video_path(), set(range(1, int(gt.frame.max()) + 1, every)))


def measure_table(name: str, report: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    """One table of the report measured again: the keys it replaces."""
    if name == "stream":
        _, frames = pets_every(report["every"])
        process, url = start_server()
        try:
            return {"stream": bench_streams(url, frames, args.stream_seconds)}
        finally:
            process.terminate()
            process.wait(timeout=30)
    if name == "detection":
        gt, frames = pets_every(report["every"])
        return {"detection": bench_detection(frames, gt, pets.default_data_dir())}
    if name == "eyelevel":
        return eyelevel.bench_eyelevel(args.mediapipe_python)  # its rows and the notes under them
    if name == "orientation":
        return {"orientation": bench_orientation(load_settings([]).server.model_path, args.mediapipe_python)}
    if name == "tracking":
        return tracking_report()
    if name == "bag":
        return {"bag": bench_bags()}
    if name == "providers":
        rows = providers.measure(["cpu"])
        rest = []
        if args.openvino_python:
            rows += providers.in_venv(args.openvino_python, ["openvino"])
            rest = providers.rest_side_by_side(args.openvino_python)
        return {"providers": rows, "providers_rest": rest}
    if name == "threads":
        return threads.bench_threads()
    if name == "precision":
        return precision.bench_precision(args.variants_out or Path(tempfile.mkdtemp(prefix="facing-variants-")))
    if name == "variants":
        return {"variants": variants.run(args.mediapipe_python, heavy_landmark_model=args.heavy_landmark_model, face_model=args.face_model)}
    return {"robot": robot.bench_robot()}


def update_tables(out: Path, names: list[str], args: argparse.Namespace, command: str) -> None:
    """Measure these tables again, in one run, and write them into the last full report."""
    report = json.loads((out / "benchmarks.json").read_text())
    for name in names:
        report.update(measure_table(name, report, args))
        report[f"{name}_command"] = command
        report[f"{name}_date"] = time.strftime("%Y-%m-%d")
    (out / "benchmarks.json").write_text(json.dumps(report, indent=1))
    (out / "benchmarks.md").write_text(markdown(report))
    print(markdown(report))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m facing.bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--every", type=int, default=4, help="use every N-th frame for detection")
    parser.add_argument("--requests", type=int, default=100, help="REST requests per measurement")
    parser.add_argument("--stream-seconds", type=float, default=12.0)
    parser.add_argument("--mediapipe-python", help="a Python with mediapipe==0.10.14 (its own venv): adds the keypoint peer")
    parser.add_argument(
        "--heavy-landmark-model", type=Path, help="BlazePose heavy as ONNX (scripts/convert_blazepose heavy PATH): adds question F"
    )
    parser.add_argument("--face-model", type=Path, help="BlazeFace as ONNX (scripts/convert_blazeface PATH): adds question G")
    parser.add_argument(
        "--openvino-python", help="a Python whose ONNX Runtime is the OpenVINO build (scripts/openvino-venv): adds its provider's rows"
    )
    parser.add_argument(
        "--variants-out", type=Path, help="where --only precision writes its fp16 and int8 models (default: a new temporary folder)"
    )
    parser.add_argument("--memory-minutes", type=float, default=10.0, help="length of the memory stream")
    parser.add_argument("--out", type=Path, default=REPO / "docs")
    parser.add_argument("--render-only", action="store_true", help="rewrite benchmarks.md from benchmarks.json, measuring nothing")
    parser.add_argument(
        "--only",
        action="append",
        choices=[
            "detection",
            "stream",
            "eyelevel",
            "robot",
            "orientation",
            "variants",
            "tracking",
            "bag",
            "providers",
            "threads",
            "precision",
        ],
        help="measure this table alone and update it in benchmarks.json (given more than once: those tables, in one run)",
    )
    args = parser.parse_args(argv)
    if args.render_only:
        (args.out / "benchmarks.md").write_text(markdown(json.loads((args.out / "benchmarks.json").read_text())))
        return
    if args.only:
        given = list(sys.argv[1:] if argv is None else argv)
        update_tables(args.out, list(dict.fromkeys(args.only)), args, " ".join(["python -m facing.bench", *given]))
        return

    data_dir = pets.default_data_dir()
    gt, frames = pets_every(args.every)
    detection = bench_detection(frames, gt, data_dir)
    print(json.dumps(detection, indent=1))

    settings = load_settings([])
    classifier_rows = bench_classifier(settings.server.model_path)
    print(json.dumps(classifier_rows, indent=1))
    orientation_rows = bench_orientation(settings.server.model_path, args.mediapipe_python)
    print(json.dumps(orientation_rows, indent=1))
    eyelevel_report = eyelevel.bench_eyelevel(args.mediapipe_python)
    print(json.dumps(eyelevel_report, indent=1))
    variants_report = variants.run(args.mediapipe_python, heavy_landmark_model=args.heavy_landmark_model, face_model=args.face_model)
    robot_report = robot.bench_robot()
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    tracked_report = tracking_report()
    print(json.dumps(tracked_report, indent=1))

    jpegs = stream_jpegs(frames, (640, 480))
    process, url = start_server()
    try:
        rest = bench_rest(url, jpegs, args.requests)
        print(json.dumps(rest, indent=1))
        stream = bench_streams(url, frames, args.stream_seconds)
        memory_report = stream_memory(url, process.pid, jpegs, args.memory_minutes)
        print(json.dumps(memory_report, indent=1))
    finally:
        process.terminate()
        process.wait(timeout=30)
    report = {
        "command": "python -m facing.bench"
        + (f" --every {args.every}" if args.every != 4 else "")
        + (f" --memory-minutes {args.memory_minutes:g}" if args.memory_minutes != 10 else "")
        + (f" --mediapipe-python {args.mediapipe_python}" if args.mediapipe_python else "")
        + (f" --heavy-landmark-model {args.heavy_landmark_model}" if args.heavy_landmark_model else "")
        + (f" --face-model {args.face_model}" if args.face_model else ""),
        "date": time.strftime("%Y-%m-%d"),
        "machine": machine(),
        "every": args.every,
        "frames": len(frames),
        "detection": detection,
        "model": {"path": str(settings.server.model_path), "test_time_mirror": classifier.config.test_time_mirror},
        "classifier": classifier_rows,
        "orientation": orientation_rows,
        **eyelevel_report,
        "variants": variants_report,
        "robot": robot_report,
        "robot_command": "python -m facing.bench --only robot",
        "robot_date": time.strftime("%Y-%m-%d"),
        "rest": rest,
        "rest_route": f"the default settings ({settings.detectors.default}, landmarks for up to {settings.landmarks.people} people)",
        "stream": stream,
        **tracked_report,
        "memory": memory_report,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "benchmarks.json").write_text(json.dumps(report, indent=1))
    (args.out / "benchmarks.md").write_text(markdown(report))
    print(markdown(report))


if __name__ == "__main__":
    main()
