"""The soak and its health probe against a real server: a short soak that sees no error, and the
memory trend's slope from samples whose slope is known."""

from __future__ import annotations

import socket

import pytest

from facing.bench.memory import trend
from facing.bench.probe import HealthProbes, healthz_status
from facing.bench.serving import default_server
from facing.bench.soak import soak
from tests.frames import encode, frame_rgb


def test_the_trend_is_the_slope_after_the_first_minute() -> None:
    samples = [(t, 400.0 if t < 60 else 500.0 + 2.0 * (t - 60) / 60) for t in range(0, 301, 5)]
    measured = trend(samples)
    assert measured["rss_after_warm_up_mib"] == 500.0 and measured["rss_max_mib"] == 508.0
    assert measured["slope_after_warm_up_mib_per_min"] == pytest.approx(2.0)


def test_a_probe_of_a_port_nobody_serves_is_a_failure_not_an_exception() -> None:
    with socket.socket() as unused:
        unused.bind(("127.0.0.1", 0))
        port = unused.getsockname()[1]
    assert healthz_status(f"http://127.0.0.1:{port}", timeout_s=1) == 0


@pytest.mark.slow
def test_a_short_soak_answers_everything_and_the_probes_see_the_server() -> None:
    with default_server() as (url, pid):
        assert healthz_status(url) == 200
        with HealthProbes(url) as probes:
            pass
        assert probes.latencies_ms and probes.failures == 0
        report = soak(url, pid, [encode(frame_rgb()[::2, ::2])], minutes=0.1)
    assert report["errors"] == 0, report["error_kinds"]
    assert report["rest_200"] == report["rest_sent"] > 0 and report["stream_frames_answered"] > 0
    assert report["healthz_failures"] == 0 and report["healthz_p99_ms"] > 0
