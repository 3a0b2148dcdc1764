"""The networks loaded from the settings: the warm-up reaches every session a call may run on."""

from __future__ import annotations

from facing.core.onnx_sessions import ThreadedSession
from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks


def test_the_warm_up_runs_each_network_alone_and_beside_another() -> None:
    networks = Networks.load(load_settings(["--server.onnx-threads", "2", "--server.onnx-busy-threads", "1"]))
    session = networks.classifier.session
    assert isinstance(session, ThreadedSession)
    networks.warm_up()
    assert session.calls["alone"] > 0 and session.calls["busy"] > 0


def test_one_thread_a_call_is_one_session_a_network() -> None:
    networks = Networks.load(load_settings(["--server.onnx-threads", "1"]))
    assert not isinstance(networks.classifier.session, ThreadedSession)
    landmarks = networks.perceiver.landmarks
    assert landmarks is not None and not isinstance(landmarks.landmarker.session, ThreadedSession)


def test_every_detector_is_loaded_and_the_default_one_perceives() -> None:
    networks = Networks.load(load_settings(["--detectors.default", "hog"]))
    assert {"hog", "haar", "movenet", "centernet"} <= set(networks.detectors)
    assert networks.detector is networks.detectors["hog"] and networks.perceiver.detector is networks.detectors["hog"]
    where = networks.runs_on()
    assert where["orientation"] == "cpu" and where["detector.hog"] == "opencv" and where["landmarks"] == "cpu"
