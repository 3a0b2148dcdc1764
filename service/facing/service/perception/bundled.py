"""The networks the service serves, bundled with it, and their cards (``service/facing/service/models/``)."""

from __future__ import annotations

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
BUNDLED_MODEL = MODELS_DIR / "orientation.onnx"  # the orientation net (facing.model's export writes it)
BUNDLED_MOVENET = MODELS_DIR / "movenet-multipose.onnx"
BUNDLED_BLAZEPOSE = MODELS_DIR / "blazepose-full.onnx"
BUNDLED_CENTERNET = MODELS_DIR / "centernet.onnx"
BUNDLED_HEAD = MODELS_DIR / "orientation-head.onnx"  # the learned head over the route (facing train-head writes it)
BUNDLED_CONFIDENCE = MODELS_DIR / "confidence.json"  # how an answer's confidence is calibrated (facing fit-confidence writes it)
