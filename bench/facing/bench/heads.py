"""Issue 37's learned heads on the eye-level training set, by leave-one-source-out (docs/variants.md).

    python -m facing.bench --only heads        # about an hour on 2 cores (H2's CNN, 99 times)
    python -m facing.bench --only heads_prior  # the second round, H1w: a few minutes

Each person's features come from the served models on its labelled box (``facing.model.head``); each
variant is trained 99 times, once per source left out, and answers for the people of that source. The
landed route's row is its plain figure on the set, as nothing of it is fitted.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import onnxruntime as ort
from numpy.typing import NDArray

from facing.bench.eyelevel import (
    SERVED_ROUTE,
    Models,
    Persons,
    classes_and_angles,
    classes_of_orientations,
    landmark_readings,
    load_images,
    load_persons,
    net_probabilities,
    row,
    scores,
    served_orientations,
    training_dir,
)
from facing.core.head_inputs import appearance_crop, head_features, mirror_features
from facing.core.orientation import pooled_probabilities
from facing.model.head import HeadInputs, leave_one_source_out, train_uniform_prior
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE
from facing.service.perception.landmarks import LANDMARKS_OUTPUT, WORLD_OUTPUT, BodyLandmarker, region_from_box
from facing.service.perception.pipeline import Orientation

H1_ROUTE, H2_ROUTE, H3_ROUTE, H1W_ROUTE = "H1", "H2", "H3", "H1w"
DESCRIPTIONS = {
    H1_ROUTE: "H1: a perceptron over the landmarks (world, image, visibility, presence), the net's probabilities and the box",
    H2_ROUTE: "H2: H1's inputs and the box at 64 × 128 through a small CNN (16, 32, 64 channels, stride 2, pooled), trained with it",
    H3_ROUTE: "H3: H1's inputs and the landmark model's own features (the layer under its landmark and world outputs)",
    H1W_ROUTE: "H1w: H1 trained with each person weighed by 1 / their class's share (a uniform class prior)",
}
# The pools of the served route's probabilities with a head's, declared with the heads (docs/variants.md).
POOL_WEIGHTS = (0.25, 0.5, 0.75)


def with_features_output(path: Path) -> tuple[ort.InferenceSession, str]:
    """The landmark model with the layer that both its landmark and its world outputs are computed
    from exposed as one more output (in memory; the bundled file is not changed), and that layer's name."""
    model = onnx.load(str(path))
    made_by = {out: node for node in model.graph.node for out in node.output}

    def source_layer(output: str) -> str:
        reshape = made_by[output]  # each output is a Reshape of a 1 × 1 convolution of the shared layer
        return str(made_by[reshape.input[0]].input[0])

    layer = source_layer(LANDMARKS_OUTPUT)
    if source_layer(WORLD_OUTPUT) != layer:
        raise ValueError(f"{path.name}: the landmark and world outputs are not read from one layer")
    model.graph.output.append(onnx.helper.make_empty_tensor_value_info(layer))
    return ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"]), layer


def appearance_features(
    persons: Persons, images: dict[str, NDArray[np.uint8]], path: Path = BUNDLED_BLAZEPOSE
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Each person's landmark-model features on their box's region, and on the region flipped
    left–right (what the person seen in a mirror gives the model)."""
    session, layer = with_features_output(path)
    name = session.get_inputs()[0].name

    def read(image: NDArray[np.uint8], box: NDArray[np.float64], mirror: bool) -> NDArray[np.float32]:
        tensor = BodyLandmarker.input_tensor(image, region_from_box(box), mirror)
        return np.asarray(session.run([layer], {name: tensor})[0], dtype=np.float32).reshape(-1)

    straight = np.stack([read(images[n], b, False) for n, b in zip(persons.image, persons.box)])
    flipped = np.stack([read(images[n], b, True) for n, b in zip(persons.image, persons.box)])
    return straight, flipped


def training_features(persons: Persons, images: dict[str, NDArray[np.uint8]], models: Models) -> NDArray[np.float32]:
    """Each person's head features, from the bundled net and landmark model on its box."""
    probabilities, _ = net_probabilities(persons, images, models.classifier)
    landmarks, _ = landmark_readings(persons, images, models.landmarker)
    return np.stack(
        [
            head_features(found.world, found.image_xy, found.visibility, found.presence, p, box)
            for found, p, box in zip(landmarks, probabilities, persons.box)
        ]
    )


def appearance_crops(persons: Persons, images: dict[str, NDArray[np.uint8]]) -> NDArray[np.uint8]:
    """Each person's box at H2's crop size."""
    return np.stack([appearance_crop(images[n], b) for n, b in zip(persons.image, persons.box)])


@dataclass(frozen=True)
class TrainingSet:
    """The training set's people, with the served route's answers and the heads' features on them."""

    persons: Persons
    images: dict[str, NDArray[np.uint8]]
    served: list[Orientation]
    served_ms: float
    features: NDArray[np.float32]

    @classmethod
    def read(cls, directory: Path | None = None) -> TrainingSet:
        directory = directory or training_dir()
        persons = load_persons(directory)
        images = load_images(directory, persons.image)
        models = Models.bundled()
        served, served_ms = served_orientations(persons, images, models)
        return cls(persons, images, served, served_ms, training_features(persons, images, models))

    @property
    def served_probabilities(self) -> NDArray[np.float64]:
        return np.array([o.probabilities for o in self.served], dtype=np.float64)

    def scored(self, probabilities: NDArray[np.float64]) -> Any:
        p = self.persons
        return scores(*classes_and_angles(probabilities), p.label, p.theta_deg, p.sure)

    def served_row(self) -> dict[str, Any]:
        p = self.persons
        return row(SERVED_ROUTE, scores(*classes_of_orientations(self.served), p.label, p.theta_deg, p.sure), self.served_ms)

    def head_rows(self, route: str, probabilities: NDArray[np.float64]) -> list[dict[str, Any]]:
        """A head's row and those of its declared pools with the served route."""
        rows = [row(route, self.scored(probabilities), None, DESCRIPTIONS[route])]
        for weight in POOL_WEIGHTS:
            pooled = pooled_probabilities(self.served_probabilities, probabilities, weight)
            rows.append(row(pool_route(route, weight), self.scored(pooled), None, pool_description(route, weight)))
        return rows


def fold_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def bench_heads(directory: Path | None = None) -> dict[str, Any]:
    """The landed route, each declared head and each declared pool of the two, scored on all the
    training set's people (every head's figure by leave-one-source-out)."""
    data = TrainingSet.read(directory)
    persons, features = data.persons, data.features
    appearance, appearance_mirrored = appearance_features(persons, data.images)
    workers = fold_workers()
    inputs = {
        H1_ROUTE: HeadInputs.of(features),
        H2_ROUTE: HeadInputs.of(features, appearance_crops(persons, data.images)),
        H3_ROUTE: HeadInputs(
            np.concatenate([features, appearance], axis=1),
            np.concatenate([mirror_features(features), appearance_mirrored], axis=1),
        ),
    }
    rows = [data.served_row()]
    seconds: dict[str, float] = {}
    for route, seen in inputs.items():
        started = time.perf_counter()
        probabilities = leave_one_source_out(seen, persons.theta_deg, persons.source, workers=workers)
        seconds[route] = round(time.perf_counter() - started, 1)
        rows += data.head_rows(route, probabilities)
    notes = {
        "persons": len(persons),
        "sources": len(set(persons.source)),
        "folds_s": seconds,
        "fold_workers": workers,
        "h3_features": appearance.shape[1],
    }
    notes["chosen"] = chosen_route(rows)
    return {"heads": rows, "heads_notes": notes}


def bench_prior_heads(directory: Path | None = None) -> dict[str, Any]:
    """The second round (docs/variants.md): H1w and its pools against the landed route, chosen by
    balanced top-1, as the first round's head lost the dev set's front views to the training set's
    prior (class 0 is 19 % of it and 51 % of the dev set)."""
    data = TrainingSet.read(directory)
    persons, workers = data.persons, fold_workers()
    started = time.perf_counter()
    probabilities = leave_one_source_out(
        HeadInputs.of(data.features), persons.theta_deg, persons.source, train=train_uniform_prior, workers=workers
    )
    seconds = round(time.perf_counter() - started, 1)
    rows = [data.served_row(), *data.head_rows(H1W_ROUTE, probabilities)]
    notes = {
        "persons": len(persons),
        "sources": len(set(persons.source)),
        "folds_s": seconds,
        "fold_workers": workers,
        "chosen": chosen_route(rows, BALANCED),
    }
    return {"heads_prior": rows, "heads_prior_notes": notes}


def pool_route(head: str, weight: float) -> str:
    return f"served×{head} {weight:g}"


def pool_description(head: str, weight: float) -> str:
    return f"the served probabilities and {head}'s pooled log-linearly, {head} weighing {weight:g}"


# docs/variants.md's cost order: H1 (and H1w) reuse what the route computes, H3 its landmark pass, H2 adds a CNN.
COST_ORDER = (H1_ROUTE, H1W_ROUTE, H3_ROUTE, H2_ROUTE)
TIE_POINTS = 0.005  # within half a point of the measure, the better within-one-class wins
TOP1, BALANCED = "top-1 (all)", "balanced accuracy"  # the first round's measure, and the second's


def head_of(route: str) -> str:
    """The head a row is made of: its own name, or the one a pool (``served×H w``) weighs."""
    return route.split("×")[1].split()[0] if "×" in route else route


def better(a: Mapping[str, Any], b: Mapping[str, Any], measure: str = TOP1) -> bool:
    """Whether row ``a`` wins over ``b`` by the declared rule: more of ``measure`` (top-1, or balanced
    top-1 in the second round), or within half a point of it the better within-one-class, or as good
    on both the cheaper."""
    top_a, top_b = a[measure], b[measure]
    if abs(top_a - top_b) > TIE_POINTS:
        return bool(top_a > top_b)
    near_a, near_b = a["within one class (all)"], b["within one class (all)"]
    if near_a != near_b:
        return bool(near_a > near_b)
    if SERVED_ROUTE in (a["route"], b["route"]):
        return bool(a["route"] == SERVED_ROUTE)  # as good as the landed route is not better: it costs nothing more
    return COST_ORDER.index(head_of(a["route"])) < COST_ORDER.index(head_of(b["route"]))


def chosen_route(rows: Sequence[Mapping[str, Any]], measure: str = TOP1) -> str | None:
    """The head or pool the declared rule serves, or None where none beats the landed route."""
    candidates = [r for r in rows if r["route"] != SERVED_ROUTE]
    if not candidates:
        return None
    best = candidates[0]
    for r in candidates[1:]:
        if better(r, best, measure):
            best = r
    served = next((r for r in rows if r["route"] == SERVED_ROUTE), None)
    if served is not None and not better(best, served, measure):
        return None
    return str(best["route"])
