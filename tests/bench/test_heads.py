"""bench.heads: the landmark model's own features exposed without changing what it answers."""

from __future__ import annotations

import numpy as np

from facing.bench.heads import BALANCED, chosen_route, head_of, with_features_output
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


def scored(route: str, top1: float, within_one: float) -> dict[str, object]:
    return {"route": route, "top-1 (all)": top1, "within one class (all)": within_one}


def test_the_rule_takes_top_1_then_within_one_then_the_cheaper_and_must_beat_the_landed_route() -> None:
    served = scored("served", 0.576, 0.846)
    assert chosen_route([served, scored("H1", 0.597, 0.843), scored("H2", 0.590, 0.90)]) == "H1"  # 0.7 points: top-1 decides
    assert chosen_route([served, scored("H1", 0.597, 0.843), scored("H2", 0.594, 0.90)]) == "H2"  # within half a point
    assert chosen_route([served, scored("H2", 0.60, 0.85), scored("served×H1 0.5", 0.60, 0.85)]) == "served×H1 0.5"  # cheaper
    assert chosen_route([served, scored("H3", 0.578, 0.840)]) is None  # within half a point of it, and worse within one
    assert chosen_route([served, scored("H3", 0.579, 0.850)]) == "H3"
    assert chosen_route([served, scored("H1", 0.576, 0.846)]) is None  # as good is not better


def test_a_pool_costs_its_head() -> None:
    assert head_of("served×H2 0.25") == "H2" and head_of("H3") == "H3"


def test_the_second_round_chooses_by_balanced_top_1() -> None:
    def balanced(route: str, top1: float, balanced: float) -> dict[str, object]:
        return {**scored(route, top1, 0.85), BALANCED: balanced}

    rows = [balanced("served", 0.576, 0.528), balanced("served×H1w 0.25", 0.603, 0.548), balanced("served×H1w 0.5", 0.615, 0.544)]
    assert chosen_route(rows) == "served×H1w 0.5"  # top-1 would take the larger weight
    assert chosen_route(rows, BALANCED) == "served×H1w 0.25"
    assert chosen_route([rows[0], balanced("H1w", 0.578, 0.496)], BALANCED) is None
