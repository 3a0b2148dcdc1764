"""The bag benchmark's rows (its section: tests/bench/test_render.py)."""

from __future__ import annotations

import pytest

from facing.bench.bags import bench_bags


@pytest.mark.slow
def test_the_bag_benchmark_runs_every_storage_and_image_type() -> None:
    rows = bench_bags(frames=2)
    assert len(rows) == 6 and all(r["frames"] == 2 and r["fps"] > 0 for r in rows)
    bags, streams = rows[:4], rows[4:]
    assert {r["run"].split(", ")[-1] for r in bags} == {"mcap", "sqlite3"}
    assert all(r["run"].startswith("stream:") and r["persons"] > 0 for r in streams)
