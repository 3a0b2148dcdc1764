"""bench.heads: the landmark model's own features exposed without changing what it answers."""

from __future__ import annotations

import numpy as np

from facing.bench.heads import with_features_output
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE
from facing.service.perception.landmarks import LANDMARKS_OUTPUT, WORLD_OUTPUT, BodyLandmarker


def test_the_exposed_layer_feeds_both_outputs_and_leaves_them_as_they_were() -> None:
    session, layer = with_features_output(BUNDLED_BLAZEPOSE)
    plain = BodyLandmarker.load(BUNDLED_BLAZEPOSE).session
    tensor = np.random.default_rng(0).uniform(0, 1, (1, 256, 256, 3)).astype(np.float32)
    name = session.get_inputs()[0].name
    features, landmarks, world = session.run([layer, LANDMARKS_OUTPUT, WORLD_OUTPUT], {name: tensor})
    expected_landmarks, expected_world = plain.run([LANDMARKS_OUTPUT, WORLD_OUTPUT], {plain.get_inputs()[0].name: tensor})
    np.testing.assert_allclose(landmarks, expected_landmarks, atol=1e-4)
    np.testing.assert_allclose(world, expected_world, atol=1e-4)
    assert features.size == 1152 and np.all(features >= 0) and np.all(features <= 6)  # a ReLU6 layer
