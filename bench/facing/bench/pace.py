"""Issue 39: does the default stream keep up with a camera? Side by side with the paper's route.

    python -m facing.bench --only pace        # about four minutes

Four real servers on this machine, measured alike in one run: the default (CenterNet, landmarks,
fusion; the stream's two stages at once), the default with one frame at a time
(``--stream.pipeline false``: what the stream did before issue 39), the default whose first stage
takes its next frame late (``--stream.handoff late``, P2 in docs/variants.md) and ``--preset paper``
(HOG and the net alone). One client's ``POST /v1/frames`` of PETS frames interleaved server by server, then
on each server in turn a stream of consecutive vtest.avi frames (768 × 576, six people a frame) at
7, 10 and 15 fps, each for ``STREAM_SECONDS``. The issue's targets are read from these rows.
"""

from __future__ import annotations

import json
from typing import Any

from facing.bench.inputs import pets_every, stream_jpegs
from facing.bench.serving import bench_stream, percentile, rest_interleaved, servers_running

SERVERS: dict[str, list[str]] = {
    "default": [],
    "default, one frame at a time": ["--stream.pipeline", "false"],
    "default, taking late (P2)": ["--stream.handoff", "late"],
    "paper": ["--preset", "paper"],
}
REFERENCE = "paper"
FRAME_RATES = (7.0, 10.0, 15.0)
STREAM_SECONDS = 10.0
REST_ROUNDS = 40
SIZE = (768, 576)
STREAM_FRAMES = 150  # consecutive frames, sent in a loop


def bench_pace() -> dict[str, Any]:
    _, frames = pets_every(1)
    jpegs = stream_jpegs(frames, SIZE, STREAM_FRAMES)
    rows: list[dict[str, Any]] = []
    with servers_running({name: {"extra_args": flags} for name, flags in SERVERS.items()}) as urls:
        rest = rest_interleaved(urls, jpegs[::10], REST_ROUNDS)
        reference_p50 = percentile(rest[REFERENCE][0], 50)
        for name, (times, found) in rest.items():
            rows.append(
                {
                    "server": name,
                    "what": "POST /v1/frames, one client, PETS frames",
                    "persons per frame": round(sum(found) / len(found), 2),
                    "p50_ms": round(percentile(times, 50), 1),
                    "p95_ms": round(percentile(times, 95), 1),
                    "p50 against paper": round(percentile(times, 50) / reference_p50, 2),
                }
            )
        for fps in FRAME_RATES:
            for name, url in urls.items():
                run = bench_stream(url, jpegs, fps, STREAM_SECONDS, SIZE)
                rows.append(
                    {
                        "server": name,
                        "what": f"stream at {fps:g} fps for {STREAM_SECONDS:g} s",
                        "sent": run["frames_sent"],
                        "answered": run["answered"],
                        "answered_per_s": round(run["answered"] / STREAM_SECONDS, 1),
                        "age_p50_ms": run["age_p50_ms"],
                        "age_p95_ms": run["age_p95_ms"],
                    }
                )
                print(json.dumps(rows[-1]), flush=True)
    return {"pace": rows, "pace_targets": targets(rows)}


def targets(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Issue 39's targets, read from the rows."""

    def stream(server: str, fps: float) -> dict[str, Any]:
        return next(r for r in rows if r["server"] == server and r["what"].startswith(f"stream at {fps:g} fps"))

    rest = {r["server"]: r for r in rows if r["what"].startswith("POST")}
    at10, at15, paper15 = stream("default", 10.0), stream("default", 15.0), stream(REFERENCE, 15.0)
    share, paper_share = at15["answered"] / max(at15["sent"], 1), paper15["answered"] / max(paper15["sent"], 1)
    found = [
        ("10 fps: every frame answered", "all", f"{at10['answered']} of {at10['sent']}", at10["answered"] >= at10["sent"]),
        ("10 fps: age p95", "≤ 120 ms", f"{at10['age_p95_ms']} ms", at10["age_p95_ms"] <= 120),
        ("15 fps: answers a second", "≥ 14", f"{at15['answered_per_s']}", at15["answered_per_s"] >= 14),
        ("15 fps: age p95", "≤ 150 ms", f"{at15['age_p95_ms']} ms", at15["age_p95_ms"] <= 150),
        (
            "15 fps: answered share against the paper route's",
            "≥ 0.95",
            f"{share / max(paper_share, 1e-9):.2f}",
            share >= 0.95 * paper_share,
        ),
        (
            "POST /v1/frames p50 against the paper route's",
            "≤ 1.1×",
            f"{rest['default']['p50 against paper']}×",
            rest["default"]["p50 against paper"] <= 1.1,
        ),
    ]
    return [{"target": t, "wanted": w, "measured": m, "met": "yes" if ok else "**no**"} for t, w, m, ok in found]
