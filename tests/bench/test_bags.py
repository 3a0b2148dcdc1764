"""The bag benchmark's rows and its section."""

from __future__ import annotations

import pytest

from facing.bench.__main__ import bag_section
from facing.bench.bags import bench_bags


@pytest.mark.slow
def test_the_bag_benchmark_runs_every_storage_and_image_type() -> None:
    rows = bench_bags(frames=2)
    assert len(rows) == 6 and all(r["frames"] == 2 and r["fps"] > 0 for r in rows)
    bags, streams = rows[:4], rows[4:]
    assert {r["run"].split(", ")[-1] for r in bags} == {"mcap", "sqlite3"}
    assert all(r["run"].startswith("stream:") and r["persons"] > 0 for r in streams)


def test_the_section_puts_the_stream_beside_the_bag_or_says_nothing() -> None:
    report = {
        "bag": [{"run": "b", "frames": 2, "persons": 3, "fps": 9.5}],
        "stream": [{"resolution": "768×576", "fps": 30.0, "answered": 100, "frames_sent": 360}],
    }
    text = bag_section(report)
    assert "answered 100 of 360 frames" in text and "| b | 2 | 3 | 9.5 |" in text
    assert bag_section({}) == ""
