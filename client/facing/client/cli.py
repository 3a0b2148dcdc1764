"""``facing-client``: classify an image, or stream a video or camera, against a Facing server.

    facing-client image frame.jpg                           # prints the JSON answer
    facing-client image frame.jpg --annotate out.jpg        # and draws it
    facing-client stream vtest.avi --out annotated.webm     # streams at the video's rate, writes an annotated video
    facing-client stream --camera 0 --max-frames 300

The server is ``--server`` (or FACING_URL, default http://127.0.0.1:8000), the API key
``--api-key`` (or FACING_API_KEY). Exit codes: 0 done, 1 the server refused or is unreachable,
2 a bad argument or file.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from facing.client.draw import draw_persons
from facing.client.rest import FacingClient, FacingClientError
from facing.client.results import StreamResult
from facing.client.stream import FacingStream


def decode(jpeg: bytes) -> NDArray[np.uint8]:
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("a frame did not decode")
    return np.asarray(image, dtype=np.uint8)


def run_image(args: argparse.Namespace) -> int:
    path = Path(args.path)
    read = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if read is None:
        print(f"facing-client: {path} is not a readable image", file=sys.stderr)
        return 2
    with FacingClient(args.server, api_key=args.api_key) as client:
        result = client.classify_frame(path, boxes=json.loads(args.boxes) if args.boxes else None)
    text = json.dumps(result.raw, indent=1)  # exactly the server's answer
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text)
    if args.annotate:
        cv2.imwrite(args.annotate, draw_persons(np.asarray(read, dtype=np.uint8), result.persons, result.timings_ms.get("total")))
    return 0


def open_video(args: argparse.Namespace) -> tuple[cv2.VideoCapture, float, int | None]:
    if args.camera is not None:
        capture = cv2.VideoCapture(int(args.camera))
        fps = args.fps or 15.0
        total = args.max_frames
    else:
        if not Path(args.path).is_file():
            raise FileNotFoundError(f"no video file at {args.path}")
        capture = cv2.VideoCapture(str(args.path))
        fps = args.fps or capture.get(cv2.CAP_PROP_FPS) or 15.0
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) or None
        total = min(count, args.max_frames) if count and args.max_frames else (count or args.max_frames)
    if not capture.isOpened():
        raise FileNotFoundError(f"cannot open {'camera ' + str(args.camera) if args.camera is not None else args.path}")
    return capture, float(fps), total


def run_stream(args: argparse.Namespace) -> int:
    try:
        capture, fps, total = open_video(args)
    except FileNotFoundError as exc:
        print(f"facing-client: {exc}", file=sys.stderr)
        return 2
    sent: list[bytes] = []  # JPEG of each sent frame, to draw the answers on afterwards
    results: dict[int, StreamResult] = {}
    with FacingStream(args.server, api_key=args.api_key) as stream:
        if args.budget_ms:
            stream.configure(budget_ms=args.budget_ms)
        started = time.perf_counter()
        # Closed before anything else is said, so that a refusal is the last line, not the bar.
        with tqdm(total=total, unit="frame", desc="streaming") as progress:
            while args.max_frames is None or len(sent) < args.max_frames:
                ok, frame = capture.read()
                if not ok:
                    break
                time.sleep(max(0.0, started + len(sent) / fps - time.perf_counter()))  # the video's own rate
                jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, 85])[1].tobytes()
                stream.send_frame(jpeg, frame_id=len(sent), timestamp=len(sent) / fps)
                sent.append(jpeg)
                while not stream.messages.empty():
                    message = stream.messages.get_nowait()
                    if isinstance(message, StreamResult):
                        results[message.frame_id] = message
                last = results[max(results)] if results else None
                progress.set_postfix(
                    answered=len(results), dropped=last.dropped if last else 0, age_ms=f"{last.age_ms:.0f}" if last else "-"
                )
                progress.update(1)
        for result in stream.results(timeout_s=max(2.0, 3 / fps)):
            results[result.frame_id] = result
            if result.frame_id == len(sent) - 1:
                break
    capture.release()
    ages = [r.age_ms for r in results.values()]
    summary = {
        "frames_sent": len(sent),
        "answered": len(results),
        "dropped": max((r.dropped for r in results.values()), default=0),
        "age_p50_ms": round(float(np.percentile(ages, 50)), 1) if ages else None,
        "age_p95_ms": round(float(np.percentile(ages, 95)), 1) if ages else None,
    }
    print(json.dumps(summary))
    if args.out and sent:
        write_annotated(sent, results, fps, Path(args.out))
    return 0


# OpenCV's FFmpeg writer prints this for every WebM: WebM stores no fourcc tag, so FFmpeg names the
# codec by its id and falls back to tag 0. It is harmless, and printed by C++ straight to the
# process's stderr, so it is held back there (``held_tag_note``).
TAG_NOTE = re.compile(r"OpenCV: FFMPEG: (tag 0x[0-9a-f]+/'.{4}' is not supported with codec id|fallback to use tag)")


@contextmanager
def held_tag_note() -> Iterator[None]:
    """Run the block with file descriptor 2 in a temporary file; pass on all it printed but ``TAG_NOTE``."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            held.seek(0)
            for line in held.read().decode(errors="replace").splitlines():
                if not TAG_NOTE.search(line):
                    print(line, file=sys.stderr)


def video_writer(out: Path, fps: float, size: tuple[int, int]) -> tuple[cv2.VideoWriter, str]:
    """A writer that browsers can play where the format allows, and the codec's name: WebM with VP8
    for ``.webm`` (VP9 took 10 times as long: 0.5 s a 768 × 576 frame on this machine's CPU, so a
    minute of video took longer to write than to stream); for other names H.264 where this OpenCV
    has an encoder, else MPEG-4 Part 2 (``mp4v``: VLC and ffplay play it, browsers do not)."""
    codecs = {"VP80": "WebM (VP8)"} if out.suffix.lower() == ".webm" else {"avc1": "MP4 (H.264)", "mp4v": "MP4 (MPEG-4 Part 2)"}
    for codec, name in codecs.items():
        with held_tag_note():
            writer = cv2.VideoWriter(str(out), cv2.VideoWriter.fourcc(*codec), fps, size)
        if writer.isOpened():
            return writer, name
    raise ValueError(f"OpenCV cannot write {out.name}: none of {list(codecs)} encodes here")


def write_annotated(sent: list[bytes], results: dict[int, StreamResult], fps: float, out: Path) -> None:
    """Each sent frame with the newest answer the client had for it: its own, or the last before it
    (what a robot acting on the stream would have known). Says what it writes, with progress."""
    started = time.perf_counter()
    first = decode(sent[0])
    writer, codec = video_writer(out, fps, (first.shape[1], first.shape[0]))
    print(f"writing {out} ({len(sent)} frames, {codec})", file=sys.stderr)
    latest: StreamResult | None = None
    for frame_id, jpeg in enumerate(tqdm(sent, unit="frame", desc="writing")):
        latest = results.get(frame_id, latest)
        frame = decode(jpeg)
        writer.write(draw_persons(frame, latest.persons, latest.age_ms) if latest else frame)
    writer.release()
    megabytes = out.stat().st_size / 1e6
    print(f"wrote {out}: {len(sent)} frames, {megabytes:.1f} MB in {time.perf_counter() - started:.1f} s", file=sys.stderr)


def parser() -> argparse.ArgumentParser:
    main_parser = argparse.ArgumentParser(prog="facing-client", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    main_parser.add_argument("--server", default=os.environ.get("FACING_URL", "http://127.0.0.1:8000"))
    main_parser.add_argument("--api-key", default=os.environ.get("FACING_API_KEY"))
    # The same two options after the subcommand, where people type them; given there, they win.
    connection = argparse.ArgumentParser(add_help=False)
    connection.add_argument("--server", default=argparse.SUPPRESS, help="the Facing server (default: FACING_URL or http://127.0.0.1:8000)")
    connection.add_argument("--api-key", default=argparse.SUPPRESS, help="the server's API key (default: FACING_API_KEY)")
    commands = main_parser.add_subparsers(dest="command", required=True)
    image = commands.add_parser("image", help="classify one image", parents=[connection])
    image.add_argument("path")
    image.add_argument("--boxes", help="JSON list of [x, y, w, h] boxes: classify exactly those")
    image.add_argument("--out", help="write the JSON answer here instead of printing it")
    image.add_argument("--annotate", help="write the image with boxes and arrows here")
    stream = commands.add_parser("stream", help="stream a video file or a camera over the WebSocket", parents=[connection])
    stream.add_argument("path", nargs="?", help="a video file")
    stream.add_argument("--camera", type=int, help="a camera index instead of a file")
    stream.add_argument("--fps", type=float, help="send rate (default: the video's)")
    stream.add_argument("--max-frames", type=int)
    stream.add_argument("--budget-ms", type=float, help="the stream's latency budget")
    stream.add_argument("--out", help="write an annotated video here: .webm (VP8, browsers play it) or .mp4")
    return main_parser


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "stream" and (args.path is None) == (args.camera is None):
        print("facing-client: stream needs a video file or --camera N, not both", file=sys.stderr)
        return 2
    try:
        return run_image(args) if args.command == "image" else run_stream(args)
    except FacingClientError as exc:
        print(f"facing-client: {exc}", file=sys.stderr)
        return 1
    except json.JSONDecodeError as exc:
        print(f"facing-client: --boxes is not JSON: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
