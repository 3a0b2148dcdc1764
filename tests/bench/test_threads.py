"""The threads benchmark: its settings reach the server as flags, its rule picks the fastest
variant for one client that keeps its answers and its throughput, and servers measured side by
side answer every request of each measure."""

from __future__ import annotations

from typing import Any

import pytest

from facing.bench import threads
from facing.bench.precision import GATED
from facing.bench.serving import side_by_side, start_server
from facing.service.config.settings import load_settings
from tests.frames import encode, frame_rgb


def test_each_variant_is_flags_the_server_takes() -> None:
    for _, config in threads.VARIANTS.values():
        settings = load_settings(threads.flags(config))
        assert settings.server.onnx_threads == config["server"]["onnx_threads"]
        assert settings.limits.max_concurrent_frames == config.get("limits", {}).get("max_concurrent_frames", 4)


def rows(speed: dict[str, float], kept: dict[str, float], shift: dict[str, float]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    serving = [{"server": n, "what": "one client", "speed_up_p50": s} for n, s in speed.items()]
    serving += [{"server": n, "what": "4 clients at once", "speed_up_answered_per_s": k} for n, k in kept.items()]
    accuracy = [{"settings": n, **{key: 0.6 + shift[n] for key in GATED}} for n in speed]
    return serving, accuracy


def test_the_rule_picks_the_fastest_variant_that_keeps_answers_and_throughput() -> None:
    names = list(threads.VARIANTS)
    serving, accuracy = rows(
        dict(zip(names, [1.0, 1.6, 1.5, 1.4])), dict(zip(names, [1.0, 0.7, 0.96, 0.95])), dict(zip(names, [0.0, 0.0, 0.006, 0.0]))
    )
    chosen = {v["variant"]: v["chosen"] for v in threads.verdicts(serving, accuracy)}
    # The fastest keeps 0.7 of the throughput, the next moves an answer by 0.6 points: the third it is.
    assert chosen == dict(zip(names, [False, False, False, True]))
    serving, accuracy = rows(dict(zip(names, [1.0, 1.6, 1.5, 1.4])), dict(zip(names, [1.0, 0.5, 0.5, 0.5])), dict.fromkeys(names, 0.0))
    assert [v["variant"] for v in threads.verdicts(serving, accuracy) if v["chosen"]] == ["threads-1"]


@pytest.mark.slow
def test_servers_side_by_side_answer_every_request_of_each_measure() -> None:
    jpegs = [encode(frame_rgb(n)) for n in (10, 90)]
    servers = {name: start_server(threads.flags(threads.VARIANTS[name][1])) for name in ("threads-1", "threads-per-core-when-alone")}
    try:
        measured = side_by_side({n: url for n, (_, url) in servers.items()}, jpegs, "two PETS frames", 4, (5.0, 2.0), (2, 2.0))
    finally:
        for process, _ in servers.values():
            process.terminate()
            process.wait(timeout=30)
    one_client = [r for r in measured if "one client" in r["what"]]
    assert [r["server"] for r in one_client] == list(servers) and one_client[0]["speed_up_p50"] == 1.0
    assert all(r["persons_per_frame"] > 0 and r["p50_ms"] > 0 for r in one_client)
    loaded = [r for r in measured if "clients at once" in r["what"]]
    assert len(loaded) == 2 and all(r["answered_per_s"] > 0 for r in loaded)
    streams = [r for r in measured if r["what"].startswith("stream")]
    assert len(streams) == 2 and all(r["answered_per_s"] > 0 and r["age_p95_ms"] > 0 for r in streams)
