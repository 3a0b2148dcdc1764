"""Execution providers: the order they are tried in, the CPU as the last resort, and what a
provider asked for but missing, or installed but not starting, does: a clear error, or a logged
fallback where the settings say so. Real ONNX Runtime sessions on the bundled orientation model."""

from __future__ import annotations

import logging
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest

from facing.core.onnx_sessions import (
    CALLS_IN_FLIGHT,
    OnnxOptions,
    ProviderError,
    ThreadedSession,
    busy_intra_op_threads,
    intra_op_threads,
    open_session,
    provider_options,
    requested,
    runs_on,
    usable_cores,
)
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


@pytest.mark.parametrize(
    ("cpu_max", "expected"),
    [("max 100000\n", None), ("100000 100000\n", 1), ("150000 100000\n", 2), ("5000 100000\n", 1), ("9900000 100000\n", None)],
)
def test_one_thread_per_core_counts_the_cores_a_container_may_use(tmp_path: Path, cpu_max: str, expected: int | None) -> None:
    affinity = len(os.sched_getaffinity(0))
    (tmp_path / "cpu.max").write_text(cpu_max)
    # None: no quota below the cores this process may run on, so those are the count.
    assert usable_cores(tmp_path / "cpu.max") == min(expected or affinity, affinity)


def test_without_a_cgroup_file_the_affinity_counts(tmp_path: Path) -> None:
    assert usable_cores(tmp_path / "absent") == len(os.sched_getaffinity(0))
    (tmp_path / "garbled").write_text("nonsense")
    assert usable_cores(tmp_path / "garbled") == len(os.sched_getaffinity(0))


def test_threads_zero_means_one_per_usable_core_and_a_number_is_kept() -> None:
    assert intra_op_threads(OnnxOptions(threads=0)) == usable_cores()
    assert intra_op_threads(OnnxOptions(threads=3)) == 3
    assert busy_intra_op_threads(OnnxOptions(threads=3, busy_threads=0)) == 3
    assert busy_intra_op_threads(OnnxOptions(threads=3, busy_threads=1)) == 1


def crops(batch: int, seed: int = 0) -> dict[str, np.ndarray]:
    return {"input": np.random.default_rng(seed).random((batch, 3, 32, 32), dtype=np.float32)}


def test_a_call_runs_on_many_threads_alone_and_on_few_while_another_runs() -> None:
    session = open_session(BUNDLED_MODEL, OnnxOptions(threads=2, busy_threads=1))
    plain = open_session(BUNDLED_MODEL, OnnxOptions(threads=1))
    assert isinstance(session, ThreadedSession) and not isinstance(plain, ThreadedSession)
    expected = plain.run(None, crops(4))[0]
    np.testing.assert_allclose(session.run(None, crops(4))[0], expected, rtol=1e-5, atol=1e-6)
    assert session.calls == {"alone": 1, "busy": 0}
    with CALLS_IN_FLIGHT.held():  # another network's call, still running
        np.testing.assert_allclose(session.run(None, crops(4))[0], expected, rtol=1e-5, atol=1e-6)
    assert session.calls == {"alone": 1, "busy": 1} and CALLS_IN_FLIGHT.count == 0


def test_calls_from_many_threads_at_once_share_out_the_sessions_and_keep_their_answers() -> None:
    session = open_session(BUNDLED_MODEL, OnnxOptions(threads=2, busy_threads=1))
    plain = open_session(BUNDLED_MODEL, OnnxOptions(threads=1))
    expected = {seed: plain.run(None, crops(2, seed))[0] for seed in range(8)}
    start = threading.Barrier(4)

    def calls(first: int) -> None:
        start.wait()
        for i in range(30):
            seed = (first + i) % 8
            np.testing.assert_allclose(session.run(None, crops(2, seed))[0], expected[seed], rtol=1e-5, atol=1e-6)

    with ThreadPoolExecutor(4) as pool:
        list(pool.map(calls, range(4)))
    assert session.calls["alone"] + session.calls["busy"] == 120 and session.calls["busy"] > 0
    assert CALLS_IN_FLIGHT.count == 0  # every call counted out, whatever ran at once


def test_an_error_in_a_call_is_counted_out_too() -> None:
    session = open_session(BUNDLED_MODEL, OnnxOptions(threads=2, busy_threads=1))
    with pytest.raises(Exception, match="input"):
        session.run(None, {"input": np.zeros((1, 3, 8, 8), dtype=np.float32)})
    assert CALLS_IN_FLIGHT.count == 0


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
