"""The ONNX orientation classifier: crops in, class probabilities out (no torch).

The session is created once at start (``OrientationClassifier.load``) and injected into the
app; the preprocessing comes from the model's own metadata (``facing.core.config.ModelConfig``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from facing.core.config import METADATA_KEY, ModelConfig
from facing.core.crop import to_network_input
from facing.core.onnx_sessions import OnnxOptions, ProviderError, open_session

# ONNX Runtime's arena keeps the largest batch it has ever run: a request of 256 boxes grew the
# server by 100 MiB for good. 32 crops a run cost the same per crop (docs/benchmarks.md).
MAX_BATCH = 32


class ModelLoadError(Exception):
    """The model file cannot serve: raised at start, never per request."""


class OrientationClassifier:
    def __init__(self, session: ort.InferenceSession, config: ModelConfig, metadata: dict[str, str]) -> None:
        self.session = session
        self.config = config
        self.metadata = metadata
        self._input_name = session.get_inputs()[0].name
        self._output_name = session.get_outputs()[0].name

    @classmethod
    def load(cls, path: Path, onnx: OnnxOptions | None = None) -> OrientationClassifier:
        """Open ``path`` and check that it is a Facing orientation model; ModelLoadError if not."""
        try:
            session = open_session(path, onnx)
        except ProviderError:
            raise
        except ValueError as exc:
            raise ModelLoadError(f"cannot load ONNX model {path}: {exc.__cause__}") from exc
        metadata = dict(session.get_modelmeta().custom_metadata_map)
        if METADATA_KEY not in metadata:
            raise ModelLoadError(f"{path} has no '{METADATA_KEY}' metadata: export it with python -m facing.model.export")
        try:
            config = ModelConfig.from_json(metadata[METADATA_KEY])
        except (ValueError, TypeError) as exc:
            raise ModelLoadError(f"{path}: bad '{METADATA_KEY}' metadata: {exc}") from exc
        inputs, outputs = session.get_inputs(), session.get_outputs()
        expected = [3, config.input_size, config.input_size]
        if len(inputs) != 1 or list(inputs[0].shape[1:]) != expected:
            raise ModelLoadError(
                f"{path}: expected one input of shape [N, {', '.join(map(str, expected))}], got {[i.shape for i in inputs]}"
            )
        if len(outputs) != 1 or outputs[0].shape[-1] != config.num_classes:
            raise ModelLoadError(f"{path}: expected one output of {config.num_classes} probabilities, got {[o.shape for o in outputs]}")
        return cls(session, config, metadata)

    def classify(self, crops: NDArray[np.uint8]) -> NDArray[np.float32]:
        """N × S × S × 3 RGB crops → N × 8 probabilities, in batches of at most ``MAX_BATCH``."""
        answers = [np.zeros((0, self.config.num_classes), dtype=np.float32)]
        for start in range(0, len(crops), MAX_BATCH):
            inputs = to_network_input(crops[start : start + MAX_BATCH], self.config)
            answers.append(np.asarray(self.session.run([self._output_name], {self._input_name: inputs})[0], dtype=np.float32))
        return np.concatenate(answers)

    def describe(self) -> dict[str, Any]:
        """The model card's metadata, as ``GET /v1/model`` returns it."""
        described: dict[str, Any] = {"config": json.loads(self.config.to_json())}
        for key, value in self.metadata.items():
            if key == METADATA_KEY:
                continue
            name = key.removeprefix("facing.")
            try:
                described[name] = json.loads(value)
            except json.JSONDecodeError:
                described[name] = value
        return described
