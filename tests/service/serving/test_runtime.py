"""What serving builds from the settings: the warm-up reaches every session a call may run on."""

from __future__ import annotations

from facing.core.onnx_sessions import ThreadedSession
from facing.service.serving.runtime import build_runtime, warm_up
from facing.service.serving.settings import load_settings


def test_the_warm_up_runs_each_network_alone_and_beside_another() -> None:
    runtime = build_runtime(load_settings(["--server.onnx-threads", "2", "--server.onnx-busy-threads", "1"]))
    session = runtime.classifier.session
    assert isinstance(session, ThreadedSession)
    warm_up(runtime)
    assert session.calls["alone"] > 0 and session.calls["busy"] > 0


def test_one_thread_a_call_is_one_session_a_network() -> None:
    runtime = build_runtime(load_settings(["--server.onnx-threads", "1"]))
    assert not isinstance(runtime.classifier.session, ThreadedSession)
    assert runtime.perceiver.landmarks is not None and not isinstance(runtime.perceiver.landmarks.landmarker.session, ThreadedSession)
