"""The ROS 2 benchmark: its ratios and its section from a small report, and a tiny real run of the
node and a server side by side."""

from __future__ import annotations

from typing import Any

import pytest

from facing.bench import render, ros2
from facing.bench.inputs import stream_jpegs
from facing.model import pets

ROWS: list[dict[str, Any]] = [
    {
        "transport": "ROS 2 (CompressedImage → /facing/persons)", "fps": 7.0, "frames_sent": 70, "answered": 63, "answered_share": 0.9,
        "latency_p50_ms": 60.0, "latency_p95_ms": 90.0, "persons_per_answer": 5.0, "placed_share": 0.8, "node_received": 70, "node_answered": 63, "node_replaced": 7, "node_failed": 0,
        "node_log": "stopped: 75 frames received, 68 answered, 7 replaced by a newer one, 0 failed",
    },
    {
        "transport": "WebSocket (WS /v1/stream)", "fps": 7.0, "frames_sent": 70, "answered": 70, "answered_share": 1.0,
        "latency_p50_ms": 50.0, "latency_p95_ms": 70.0, "server_age_p50_ms": 45.0, "persons_per_answer": 5.0, "dropped": 0, "errors": 0,
    },
]  # fmt: skip


def test_the_ratios_are_the_nodes_figures_over_the_streams_at_each_rate() -> None:
    assert ros2.ratios(ROWS) == [{"fps": 7.0, "latency_p50 ROS 2 / WebSocket": 1.2, "answered_share ROS 2 / WebSocket": 0.9}]
    assert ros2.ratios(ROWS[:1]) == []
    one_at_a_time = {**ROWS[0], "transport": ros2.ROS2_ONE_AT_A_TIME, "latency_p50_ms": 100.0}
    assert ros2.ratios([one_at_a_time, *ROWS]) == ros2.ratios(ROWS)  # the ratios are the default node's


def test_the_section_says_how_it_was_made_what_each_latency_is_and_what_the_ratios_say() -> None:
    report = {
        "ros2": ROWS, "ros2_ratios": ros2.ratios(ROWS), "ros2_seconds": 10.0, "ros2_frames": 40,
        "ros2_command": "python -m facing.bench --only ros2", "ros2_date": "2026-12-23",
        "ros2_machine": {"python": "3.11.2", "cpus": 2, "processor": "x86_64", "platform": "Linux"},
    }  # fmt: skip
    text = render.ros2_section(report)
    assert text.startswith("## ROS 2:")
    assert "Made by `python -m facing.bench --only ros2` on 2026-12-23 (Python 3.11.2, 2 CPUs, x86_64). " in text
    assert "right before the image's `write`" in text and "`server_age_p50_ms` is the server's own `age_ms`" in text
    assert "at 7 fps the node's median latency is 1.2× the stream's, its answered share 0.9× the stream's." in text
    assert (
        "| ROS 2 (CompressedImage → /facing/persons) | 7.0 | 70 | 63 | 0.9 | 60.0 | 90.0 |  | 5.0 | 0.8 |  |  | 70 | 63 | 7 | 0 |" in text
    )
    assert "| 7.0 | 1.2 | 0.9 |" in text
    assert "`stopped: 75 frames received, 68 answered, 7 replaced by a newer one, 0 failed` (7 fps)" in text
    assert render.ros2_section({}) == ""


@pytest.mark.slow
def test_a_tiny_run_answers_frames_on_both_transports_and_records_the_nodes_counts() -> None:
    jpegs = stream_jpegs(pets.read_frames(pets.default_video_path(), {1, 2, 3}), (640, 480))
    measured = ros2.bench_ros2(jpegs, rates=(4.0,), seconds=1.5)
    node, one_at_a_time, stream = measured["ros2"]
    assert node["transport"] == ros2.ROS2_TRANSPORT and stream["transport"].startswith("WebSocket")
    assert one_at_a_time["transport"] == ros2.ROS2_ONE_AT_A_TIME and 0 < one_at_a_time["answered"] <= 6
    assert node["frames_sent"] == stream["frames_sent"] == 6
    assert 0 < node["answered"] <= node["node_received"] <= 6 and node["node_answered"] == node["answered"]
    assert node["node_failed"] == 0 and node["node_log"].startswith("stopped: ")
    assert node["persons_per_answer"] > 0 and node["placed_share"] > 0  # the CameraInfo and the mount reached the node
    assert stream["answered"] > 0 and 0 < node["latency_p50_ms"] < 10_000 and 0 < stream["latency_p50_ms"] < 10_000
    assert stream["server_age_p50_ms"] <= stream["latency_p50_ms"]
    assert [r["fps"] for r in measured["ros2_ratios"]] == [4.0]
