"""Execution providers on a real server: where each network runs is in /v1/model, /metrics and
the start's log; a provider that is missing stops the start, or falls back where the settings say so."""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import onnxruntime as ort
import pytest

from tests.frames import encode, frame_rgb
from tests.integration.conftest import running_server, start_server

pytestmark = pytest.mark.slow
NETWORKS = {"orientation", "detector.centernet", "detector.movenet", "landmarks"}


def test_the_server_says_where_each_network_runs(http: httpx.Client) -> None:
    networks = http.get("/v1/model").json()["serving"]["networks"]
    assert set(networks) >= NETWORKS and {networks[n] for n in NETWORKS} == {"cpu"}
    assert networks["detector.hog"] == "opencv" and networks["detector.haar"] == "opencv"
    metrics = http.get("/metrics").text
    assert 'facing_network_provider{network="orientation",provider="cpu"} 1.0' in metrics


@pytest.mark.skipif("CUDAExecutionProvider" in ort.get_available_providers(), reason="this ONNX Runtime has CUDA")
def test_a_missing_provider_stops_the_start_or_falls_back_as_asked(tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    process, _ = start_server(["--server.providers", "cuda,cpu"], log_path=log)
    assert process.wait(timeout=60) == 2
    assert "execution provider cuda is not installed" in log.read_text()
    with running_server(["--server.providers", "cuda", "--server.provider-fallback", "true"], log_path=log) as url:
        networks = httpx.get(f"{url}/v1/model", timeout=30).json()["serving"]["networks"]
    assert {networks[n] for n in NETWORKS} == {"cpu"}
    text = log.read_text()
    assert "cuda is not installed; falling back" in text and "orientation on cpu" in text


def test_frames_at_once_get_the_answers_of_frames_one_by_one_whatever_threads_they_ran_on() -> None:
    """A call alone runs on a thread a core and one while another runs on one thread, each on its
    own session (core/onnx_sessions.ThreadedSession): eight clients at once must read what one reads."""
    jpegs = [encode(frame_rgb(n)) for n in (10, 60, 120, 180)]
    with running_server(["--server.onnx-threads", "2", "--server.onnx-busy-threads", "1"]) as url:
        assert httpx.get(f"{url}/v1/model", timeout=30).json()["serving"]["onnx_threads"] == {"alone": 2, "busy": 1}

        def answer(jpeg: bytes) -> list[tuple[int, list[float]]]:
            response = httpx.post(f"{url}/v1/frames", content=jpeg, headers={"Content-Type": "image/jpeg"}, timeout=120)
            return [(p["orientation"]["class"], p["box"]) for p in response.raise_for_status().json()["persons"]]

        alone = [answer(jpeg) for jpeg in jpegs]
        with ThreadPoolExecutor(8) as pool:
            at_once = list(pool.map(answer, jpegs * 4))
        metrics = httpx.get(f"{url}/metrics", timeout=30).text
    calls = {how: float(re.search(rf'facing_network_calls_total{{threads="{how}"}} (\S+)', metrics)[1]) for how in ("alone", "busy")}
    assert calls["alone"] > 0 and calls["busy"] > 0  # both sessions served: frames did overlap
    for i, seen in enumerate(at_once):
        expected = alone[i % len(jpegs)]
        assert [c for c, _ in seen] == [c for c, _ in expected]
        np.testing.assert_allclose([b for _, b in seen], [b for _, b in expected], atol=1e-3)


def test_one_thread_a_call_is_a_setting_and_is_reported() -> None:
    with running_server(["--server.onnx-threads", "1"]) as url:
        assert httpx.get(f"{url}/v1/model", timeout=30).json()["serving"]["onnx_threads"] == {"alone": 1, "busy": 1}
