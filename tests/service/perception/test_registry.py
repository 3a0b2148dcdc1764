"""The detector registry: every detector is one module and one line, and what is made from the
list (settings, the docs' table, the built detectors, the protocol's names) follows it. A fake
detector is added here the way a new one would be, and served."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np
import pytest
from numpy.typing import NDArray
from pydantic import BaseModel, Field, create_model

from facing.core.boxes import BoxCalibration
from facing.core.onnx_sessions import OnnxOptions
from facing.service.config.settings import Settings, load_settings
from facing.service.config.settings_doc import markdown
from facing.service.perception.detectors.base import Detections, DetectorSpec, Shared, WithinSide
from facing.service.perception.detectors.registry import DETECTOR_NAMES, DETECTORS, build_detectors, detector_settings, detectors_table


# --- what a new detector's module holds ----------------------------------------------------
class FakeSettings(BaseModel):
    width: float = Field(40.0, gt=0, description="the width of the one person it finds")


class FakeDetector:
    """Finds one person at the left edge of every frame, ``width`` pixels wide."""

    name = "fake"
    cost_follows_area = False
    runs_on = "cpu"

    def __init__(self, width: float) -> None:
        self.width = width
        self.calibration = BoxCalibration()

    def detect(self, image: NDArray[np.uint8]) -> Detections:
        height = image.shape[0]
        return Detections(np.array([[0.0, 0.0, self.width, float(height)]]), np.array([0.9]))


def build(settings: FakeSettings, shared: Shared) -> FakeDetector:
    return FakeDetector(settings.width)


FAKE = DetectorSpec("fake", "a detector that finds one person at the left edge", FakeSettings, build)
# --- and the registry's one line -------------------------------------------------------------
WITH_FAKE = (*DETECTORS, FAKE)


def settings_with_fake() -> type[Settings]:
    groups = detector_settings(WITH_FAKE)
    model: type[Settings] = create_model("Settings", __base__=Settings, detectors=(groups, Field(default_factory=groups)))
    return model


def test_the_names_the_registry_makes_are_its_modules_own() -> None:
    assert DETECTOR_NAMES == ("hog", "haar", "movenet", "centernet", "yolo")
    built = build_detectors(load_settings([]).detectors, OnnxOptions(), max_side=1280)
    assert set(built) == set(DETECTOR_NAMES) - {"yolo"}  # yolo needs a model of the user's own
    assert all(isinstance(d, WithinSide) and d.name == d.inner.name == name for name, d in built.items())  # type: ignore[attr-defined]


def test_a_registered_detector_gets_its_settings_group_from_flags_and_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACING_DETECTORS__DEFAULT", "fake")
    settings = settings_with_fake()(_cli_parse_args=["--detectors.fake.width", "55"])
    assert settings.detectors.default == "fake" and settings.detectors.own(FAKE).width == 55.0
    built = build_detectors(settings.detectors, OnnxOptions(), max_side=1280)
    assert set(built) == {*DETECTOR_NAMES, "fake"} - {"yolo"}
    assert built["fake"].detect(np.zeros((100, 200, 3), dtype=np.uint8)).boxes.tolist() == [[0.0, 0.0, 55.0, 100.0]]
    with pytest.raises(ValueError, match="greater than 0"):
        settings_with_fake()(_cli_parse_args=["--detectors.fake.width", "0"])


def test_a_registered_detector_is_in_the_docs_tables() -> None:
    assert "| `fake` | a detector that finds one person at the left edge | `detectors.fake.width` |" in detectors_table(WITH_FAKE)
    assert "`--detectors.fake.width` | `FACING_DETECTORS__FAKE__WIDTH` | `40.0`" in markdown(settings_with_fake())


def test_a_name_outside_the_registry_is_refused() -> None:
    with pytest.raises(ValueError, match="must be one of hog, haar, movenet, centernet, yolo, fake, not 'sonar'"):
        settings_with_fake()(detectors={"default": "sonar"})


@pytest.mark.slow
def test_a_registered_detector_is_served(tmp_path: Any) -> None:
    import cv2

    from facing.service.serving.http.app import create_app
    from tests.frames import frame_rgb
    from tests.integration.conftest import serve_in_thread

    settings = settings_with_fake()(_cli_parse_args=["--detectors.default", "fake", "--landmarks.people", "0"])
    detectors = build_detectors(settings.detectors, OnnxOptions(), max_side=1280)
    jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame_rgb(), cv2.COLOR_RGB2BGR))[1].tobytes()
    with serve_in_thread(create_app(settings, detectors=detectors)) as url:
        model = httpx.get(f"{url}/v1/model").json()
        answer = httpx.post(f"{url}/v1/frames", files={"image": ("f.jpg", jpeg, "image/jpeg")}).json()
    assert model["serving"]["detector"] == "fake" and "fake" in model["serving"]["detectors"]
    assert [p["box"] for p in answer["persons"]] == [[0.0, 0.0, 40.0, 576.0]]
