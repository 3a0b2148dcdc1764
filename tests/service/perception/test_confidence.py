"""The confidence calibration the service loads, and what it does to an answer (perception.confidence, pipeline)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.core.calibration import ConfidenceCalibration
from facing.service.perception.bundled import BUNDLED_CONFIDENCE
from facing.service.perception.confidence import CalibrationLoadError, load_calibration, save_calibration
from facing.service.perception.landmarks import BodyLandmarks, Region
from facing.service.perception.pipeline import fused_orientation


def test_the_bundled_calibration_is_the_one_the_benchmark_chose() -> None:
    import json

    calibration = load_calibration(BUNDLED_CONFIDENCE)
    recorded = json.loads((Path(__file__).resolve().parents[3] / "docs" / "benchmarks.json").read_text(encoding="utf-8"))
    assert calibration.kind == recorded["confidence_notes"]["chosen"]
    np.testing.assert_allclose(calibration.weights, recorded["confidence_notes"]["calibration"]["weights"], rtol=1e-6)


def test_a_calibration_saved_is_loaded_as_it_was(tmp_path: Path) -> None:
    calibration = ConfidenceCalibration("K2", weights=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6), bias=-0.5)
    save_calibration(calibration, tmp_path / "c.json", "a test")
    assert load_calibration(tmp_path / "c.json") == calibration


@pytest.mark.parametrize(
    ("text", "said"),
    [
        ("{", "cannot read"),
        ("[1, 2]", "JSON object"),
        ('{"temperature": 1}', "not a confidence calibration"),
        ('{"kind": "K2", "weights": [1]}', "weights"),
        ('{"kind": "K1", "temperature": "warm"}', "not a confidence calibration"),
    ],
)
def test_a_bad_calibration_file_says_what_is_wrong(tmp_path: Path, text: str, said: str) -> None:
    (tmp_path / "c.json").write_text(text)
    with pytest.raises(CalibrationLoadError, match=said):
        load_calibration(tmp_path / "c.json")
    with pytest.raises(CalibrationLoadError, match="cannot read"):
        load_calibration(tmp_path / "missing.json")


def landmarks(theta_deg: float, confidence: float) -> BodyLandmarks:
    return BodyLandmarks(Region(50.0, 100.0, 200.0), np.zeros((33, 2)), np.zeros((33, 3)), np.ones(33), 0.9, theta_deg, confidence)


def test_calibration_sets_the_confidence_and_keeps_the_class() -> None:
    net = np.array([0.05, 0.1, 0.5, 0.2, 0.05, 0.04, 0.03, 0.03])
    plain = fused_orientation(net, 150.0, None, 0.0, landmarks(80.0, 0.9))
    calibrated = fused_orientation(net, 150.0, None, 0.0, landmarks(80.0, 0.9), calibration=load_calibration(BUNDLED_CONFIDENCE))
    assert plain.confidence == pytest.approx(max(plain.probabilities), abs=1e-6)  # uncalibrated: the largest as it is
    assert calibrated.class_ == plain.class_ and abs(calibrated.continuous_deg - plain.continuous_deg) < 22.5
    assert calibrated.confidence == pytest.approx(max(calibrated.probabilities), abs=1e-6)
    assert calibrated.confidence != pytest.approx(plain.confidence, abs=1e-3)
    # The landmarks agreeing, and sure, make the answer surer than the net alone
    alone = fused_orientation(net, 150.0, None, 0.0, None, calibration=load_calibration(BUNDLED_CONFIDENCE))
    assert calibrated.confidence is not None and alone.confidence is not None and calibrated.confidence > alone.confidence
