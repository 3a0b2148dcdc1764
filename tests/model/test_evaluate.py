from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from facing.model.baselines import hog_features
from facing.model.dataset import CropSet
from facing.model.evaluate import evaluate_probabilities, model_probabilities, write_report
from facing.service.perception.bundled import BUNDLED_MODEL


def test_reports_hold_the_papers_measures(tmp_path: Path) -> None:
    labels = np.array([0, 1, 2, 2])
    crops = CropSet(np.zeros((4, 32, 32, 3), np.uint8), labels, labels * 45.0)
    evaluation = evaluate_probabilities("toy", np.eye(8)[[0, 1, 2, 3]], crops)
    write_report(evaluation, tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["top1"] == 0.75 and metrics["within_one_class"] == 1.0
    assert metrics["per_class_recall"]["90°"] == 0.5
    assert metrics["confusion"][2][3] == 1
    assert "| toy | 75.0 % | 100.0 % |" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "confusion.png").stat().st_size > 1000


@pytest.mark.slow
def test_the_bundled_model_evaluates_to_its_card(pets_dir: Path, video_path: Path) -> None:
    import onnxruntime as ort

    probabilities, crops = model_probabilities(BUNDLED_MODEL)
    card = json.loads(ort.InferenceSession(str(BUNDLED_MODEL)).get_modelmeta().custom_metadata_map["facing.metrics"])["val"]
    evaluation = evaluate_probabilities("bundled", probabilities, crops)
    assert evaluation.metrics["top1"] == pytest.approx(card["top1"], abs=1e-6)


def test_hog_features_have_a_fixed_length() -> None:
    features = hog_features(np.random.default_rng(0).integers(0, 255, (3, 32, 32, 3), dtype=np.uint8))
    assert features.shape == (3, 1764) and np.isfinite(features).all()
