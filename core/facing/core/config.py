"""The one model configuration that training, export and serving all read.

Export writes it into the ONNX file's metadata (key ``facing.config``); the service reads it
back from there, so a bundled model always carries the preprocessing it was trained with.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Literal

from facing.core.orientation import NUM_CLASSES, class_centres_deg

CropMode = Literal["square", "stretch"]
Normalisation = Literal["fixed", "per_image"]
METADATA_KEY = "facing.config"


@dataclass(frozen=True)
class ModelConfig:
    architecture: str = "paper"  # the paper's 2×conv5x5/64 + LRN, FC 384, FC 192, softmax 8
    input_size: int = 32  # crops are resized to input_size × input_size (the paper: 32)
    channels: Literal["RGB"] = "RGB"
    mean: tuple[float, float, float] = (0.5, 0.5, 0.5)  # per channel, after scaling to [0, 1]
    std: tuple[float, float, float] = (0.25, 0.25, 0.25)
    # "fixed": (x − mean) / std with the values above; "per_image": each crop to zero mean and
    # unit variance over all its pixels (TensorFlow's per_image_standardization), which
    # discounts lighting and clothing brightness.
    normalisation: Normalisation = "per_image"
    # "square": a square of side max(w, h)·context centred on the box, padded by edge
    # replication where it leaves the frame; "stretch": the box itself, context-scaled,
    # resized without keeping its aspect (as the paper resized YOLO boxes).
    crop_mode: CropMode = "stretch"
    crop_context: float = 1.1  # box sides are scaled by this before cutting
    # Average the answers for the crop and its mirror image (class k ↔ (8 − k) mod 8); built
    # into the exported graph, so the service needs to know nothing about it.
    test_time_mirror: bool = False
    class_centres_deg: tuple[float, ...] = field(default_factory=lambda: tuple(float(c) for c in class_centres_deg()))

    def __post_init__(self) -> None:
        # Every label, fusion, metric and response reads classes in docs/orientation.md's one
        # convention, 8 of 45° centred on 45k; a model that says otherwise would be read wrong everywhere.
        convention = tuple(float(c) for c in class_centres_deg())
        if tuple(self.class_centres_deg) != convention:
            raise ValueError(
                f"class_centres_deg must be the convention's {NUM_CLASSES} classes centred on 45k degrees"
                f" {list(convention)} (docs/orientation.md), not {list(self.class_centres_deg)}"
            )

    @property
    def num_classes(self) -> int:
        return len(self.class_centres_deg)

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> ModelConfig:
        raw = json.loads(text)
        if not isinstance(raw, dict):
            raise ValueError("model config must be a JSON object")
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(raw) - known
        if unknown:
            raise ValueError(f"unknown model config keys: {sorted(unknown)}")
        for key in ("mean", "std", "class_centres_deg"):
            if key in raw:
                raw[key] = tuple(float(v) for v in raw[key])
        return cls(**raw)
