"""Execution providers: the order they are tried in, the CPU as the last resort, and what a
provider asked for but missing, or installed but not starting, does: a clear error, or a logged
fallback where the settings say so. Real ONNX Runtime sessions on the bundled orientation model."""

from __future__ import annotations

import logging
from pathlib import Path

import onnxruntime as ort
import pytest

from facing.core.onnx_sessions import OnnxOptions, ProviderError, open_session, provider_options, requested, runs_on
from facing.service.perception.bundled import BUNDLED_MODEL


def test_providers_are_tried_in_the_order_given_with_the_cpu_last() -> None:
    assert requested(OnnxOptions()) == ["CPUExecutionProvider"]
    assert requested(OnnxOptions(providers=("tensorrt", "cuda"))) == [
        "TensorrtExecutionProvider",
        "CUDAExecutionProvider",
        "CPUExecutionProvider",
    ]
    # The CPU named first still goes last: it takes every node, so nothing after it would run.
    assert requested(OnnxOptions(providers=("cpu", "openvino", "openvino"))) == ["OpenVINOExecutionProvider", "CPUExecutionProvider"]


def test_tensorrt_keeps_its_engines_where_a_cache_is_given(tmp_path: Path) -> None:
    cached = provider_options("TensorrtExecutionProvider", OnnxOptions(tensorrt_cache=tmp_path))
    assert cached["trt_engine_cache_enable"] is True and cached["trt_engine_cache_path"] == str(tmp_path)
    assert provider_options("TensorrtExecutionProvider", OnnxOptions()) == {}
    assert provider_options("CUDAExecutionProvider", OnnxOptions(tensorrt_cache=tmp_path)) == {}


def test_the_default_runs_on_the_cpu() -> None:
    assert runs_on(open_session(BUNDLED_MODEL)) == "cpu"


@pytest.mark.skipif("CUDAExecutionProvider" in ort.get_available_providers(), reason="this ONNX Runtime has CUDA")
def test_a_provider_that_is_not_installed_stops_the_start_by_name() -> None:
    with pytest.raises(ProviderError, match=r"execution provider cuda is not installed; this ONNX Runtime has .*cpu"):
        open_session(BUNDLED_MODEL, OnnxOptions(providers=("cuda", "cpu")))


@pytest.mark.skipif("CUDAExecutionProvider" in ort.get_available_providers(), reason="this ONNX Runtime has CUDA")
def test_with_fallback_a_missing_provider_is_logged_and_the_next_one_runs(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="facing"):
        session = open_session(BUNDLED_MODEL, OnnxOptions(providers=("tensorrt", "cuda"), fallback=True))
    assert runs_on(session) == "cpu"
    assert "tensorrt is not installed; falling back" in caplog.text and "cuda is not installed; falling back" in caplog.text


def test_a_provider_installed_but_not_starting_is_an_error_or_a_logged_fallback(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    # ONNX Runtime itself drops a provider it cannot start, with a log line only (CUDA without its
    # libraries): here, one that this build lacks but is said to be installed.
    monkeypatch.setattr(ort, "get_available_providers", lambda: ["CUDAExecutionProvider", "CPUExecutionProvider"])
    with pytest.raises(ProviderError, match="execution provider cuda is installed but did not start"):
        open_session(BUNDLED_MODEL, OnnxOptions(providers=("cuda",)))
    with caplog.at_level(logging.WARNING, logger="facing"):
        session = open_session(BUNDLED_MODEL, OnnxOptions(providers=("cuda",), fallback=True))
    assert runs_on(session) == "cpu" and "cuda did not start; falling back" in caplog.text


def test_a_file_that_is_no_model_is_still_a_load_error(tmp_path: Path) -> None:
    (tmp_path / "x.onnx").write_bytes(b"not onnx")
    with pytest.raises(ValueError, match="is not a loadable ONNX model"):
        open_session(tmp_path / "x.onnx")
