"""The learned orientation head (issue 37): what the route computes of a person in, eight class
probabilities out, pooled with the route's own.

The head is an ONNX graph made by ``facing train-head`` (``facing.bench.fit_head``) on the eye-level
training set. It takes ``features`` (N × F, ``facing.core.head_inputs.head_features``) and, for a
head that sees appearance, ``crops`` (N × 3 × 128 × 64 RGB in 0…1, ``appearance_crop``); it gives
``probabilities`` (N × 8). Its metadata (``facing.head``) says which variant it is and the weight its
probabilities get in the log-linear pool with the route's (``core.orientation.pooled_probabilities``),
both chosen by leave-one-source-out on the training set (``docs/variants.md``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from facing.core.head_inputs import FEATURES, appearance_crop, crop_input, head_features
from facing.core.onnx_sessions import OnnxOptions, open_session
from facing.service.perception.landmarks import BodyLandmarks

HEAD_METADATA_KEY = "facing.head"
FEATURES_INPUT, CROPS_INPUT, PROBABILITIES_OUTPUT = "features", "crops", "probabilities"


@dataclass(frozen=True)
class HeadCard:
    """What the head's metadata says of it."""

    variant: str  # the declared variant it is (docs/variants.md), e.g. "H2"
    weight: float  # its probabilities' weight in the pool with the route's, 0…1
    appearance: bool  # whether it reads the person's crop


class OrientationHead:
    """One ONNX session of the head, created at startup and injected where landmarks are read."""

    def __init__(self, session: ort.InferenceSession, card: HeadCard) -> None:
        names = {i.name: i for i in session.get_inputs()}
        expected = {FEATURES_INPUT, CROPS_INPUT} if card.appearance else {FEATURES_INPUT}
        if set(names) != expected:
            raise ValueError(f"the head's inputs are {sorted(names)}, its card says {sorted(expected)}")
        width = names[FEATURES_INPUT].shape[1]
        if width != FEATURES:
            raise ValueError(f"the head reads {width} features a person; this service builds {FEATURES}")
        self.session, self.card = session, card

    @classmethod
    def load(cls, path: Path, onnx: OnnxOptions | None = None) -> OrientationHead:
        session = open_session(path, onnx)
        meta = session.get_modelmeta().custom_metadata_map
        if HEAD_METADATA_KEY not in meta:
            raise ValueError(f"{path}: not a Facing orientation head (no '{HEAD_METADATA_KEY}' metadata)")
        card = json.loads(meta[HEAD_METADATA_KEY])
        return cls(session, HeadCard(str(card["variant"]), float(card["weight"]), bool(card["appearance"])))

    def probabilities(
        self,
        image_of: dict[int, NDArray[np.uint8]],
        boxes: NDArray[np.floating],
        net: NDArray[np.floating],
        read: dict[int, BodyLandmarks],
    ) -> dict[int, NDArray[np.float64]]:
        """The head's probabilities for each person whose landmarks were read (person ``i`` seen in
        ``image_of[i]``, its box ``boxes[i]``, the net's answer ``net[i]``), in one batch."""
        people = sorted(read)
        if not people:
            return {}
        features = np.stack(
            [head_features(read[i].world, read[i].image_xy, read[i].visibility, read[i].presence, net[i], boxes[i]) for i in people]
        )
        crops = np.stack([appearance_crop(image_of[i], boxes[i]) for i in people]) if self.card.appearance else None
        out = self.run(features, crops)
        return {i: out[n] for n, i in enumerate(people)}

    def run(self, features: NDArray[np.float32], crops: NDArray[np.uint8] | None = None) -> NDArray[np.float64]:
        """The head on a batch of ``head_features`` rows (and, for a head that sees appearance, the
        crops, ``appearance_crop``): N × 8 probabilities."""
        feeds = {FEATURES_INPUT: np.asarray(features, dtype=np.float32)}
        if self.card.appearance:
            if crops is None:
                raise ValueError(f"the head {self.card.variant} sees each person's crop; none was given")
            feeds[CROPS_INPUT] = crop_input(crops)
        return np.asarray(self.session.run([PROBABILITIES_OUTPUT], feeds)[0], dtype=np.float64)
