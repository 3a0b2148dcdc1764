"""Execution providers on a real server: where each network runs is in /v1/model, /metrics and
the start's log; a provider that is missing stops the start, or falls back where the settings say so."""

from __future__ import annotations

from pathlib import Path

import httpx
import onnxruntime as ort
import pytest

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
