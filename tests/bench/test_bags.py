"""The bag benchmark's rows (its section: tests/bench/test_render.py)."""

from __future__ import annotations

import pytest

from facing.bench.bags import bench_bags


@pytest.mark.slow
def test_the_bag_benchmark_runs_every_storage_and_image_type() -> None:
    rows = bench_bags(frames=2)
    assert len(rows) == 7 and all(r["frames"] == 2 and r["fps"] > 0 for r in rows)
    bags, one_at_a_time, streams = rows[:4], rows[4], rows[5:]
    assert {r["run"].split(", ")[-1] for r in bags} == {"mcap", "sqlite3"}
    assert one_at_a_time["run"].endswith("one frame at a time (--stream.pipeline false)") and one_at_a_time["persons"] == bags[0]["persons"]
    assert all(r["run"].startswith("stream:") and r["persons"] > 0 for r in streams)
