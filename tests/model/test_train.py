"""A tiny end-to-end run: train on real PETS crops, export, serve the result."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from model.export import export
from model.train import parse_args, train
from service.classifier import OrientationClassifier

pytestmark = pytest.mark.slow


def test_a_tiny_training_run_exports_a_servable_model(
    tmp_path: Path, pets_dir: Path, video_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("FACING_CACHE_DIR", str(tmp_path / "cache"))
    cfg = parse_args(["--out", str(tmp_path / "run"), "--steps", "30", "--eval-every", "10", "--jitter-copies", "1"])
    summary = train(cfg)
    for name in ("checkpoint.pt", "history.json", "metrics.json", "learning_curve.png"):
        assert (tmp_path / "run" / name).is_file(), name
    history = json.loads((tmp_path / "run" / "history.json").read_text())
    assert [h["step"] for h in history] == [10, 20, 30]
    assert history[-1]["train_loss"] < history[0]["train_loss"] + 0.5  # it trains, it does not diverge
    assert summary["data"]["train_boxes"] == 2064 and summary["data"]["val_boxes"] == 681

    result = export(tmp_path / "run" / "checkpoint.pt", tmp_path / "bundle")
    card = (tmp_path / "bundle" / "MODEL_CARD.md").read_text()
    assert f"{100 * result['val']['top1']:.1f} %" in card
    classifier = OrientationClassifier.load(Path(result["path"]))
    probabilities = classifier.classify(np.zeros((2, 32, 32, 3), dtype=np.uint8))
    assert probabilities.shape == (2, 8)


def test_training_is_deterministic_for_a_seed(tmp_path: Path, pets_dir: Path, video_path: Path) -> None:
    runs = []
    for name in ("a", "b"):
        summary = train(parse_args(["--out", str(tmp_path / name), "--steps", "10", "--eval-every", "10", "--jitter-copies", "1"]))
        runs.append(summary["val"])
    assert runs[0] == runs[1]
