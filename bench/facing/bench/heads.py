"""Issue 37's learned heads on the eye-level training set, by leave-one-source-out (docs/variants.md).

    python -m facing.bench --only heads        # a few minutes on 2 cores

Each person's features come from the served models on its labelled box (``facing.model.head``); each
variant is trained 99 times, once per source left out, and answers for the people of that source. The
landed route's row is its plain figure on the set, as nothing of it is fitted.
"""

from __future__ import annotations

import time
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
from facing.model.head import head_features, leave_one_source_out, mirror_features
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE
from facing.service.perception.landmarks import LANDMARKS_OUTPUT, WORLD_OUTPUT, BodyLandmarker, region_from_box

H1_ROUTE, H3_ROUTE = "H1", "H3"
H1_DESCRIPTION = "H1: a perceptron over the landmarks (world, image, visibility, presence), the net's probabilities and the box"
H3_DESCRIPTION = "H3: H1's inputs and the landmark model's own features (the layer under its landmark and world outputs)"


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


def bench_heads(directory: Path | None = None) -> dict[str, Any]:
    """The landed route and each measured head, scored on all the training set's people."""
    directory = directory or training_dir()
    persons = load_persons(directory)
    images = load_images(directory, persons.image)
    models = Models.bundled()
    served, served_ms = served_orientations(persons, images, models)
    features = training_features(persons, images, models)
    started = time.perf_counter()
    h1 = leave_one_source_out(features, persons.theta_deg, persons.source)
    folds_s = time.perf_counter() - started
    appearance, appearance_mirrored = appearance_features(persons, images)
    h3 = leave_one_source_out(
        np.concatenate([features, appearance], axis=1),
        persons.theta_deg,
        persons.source,
        mirrored=np.concatenate([mirror_features(features), appearance_mirrored], axis=1),
    )
    rows = [
        row(SERVED_ROUTE, scores(*classes_of_orientations(served), persons.label, persons.theta_deg, persons.sure), served_ms),
        row(H1_ROUTE, scores(*classes_and_angles(h1), persons.label, persons.theta_deg, persons.sure), None, H1_DESCRIPTION),
        row(H3_ROUTE, scores(*classes_and_angles(h3), persons.label, persons.theta_deg, persons.sure), None, H3_DESCRIPTION),
    ]
    notes = {
        "persons": len(persons),
        "sources": len(set(persons.source)),
        "h1_folds_s": round(folds_s, 1),
        "h3_features": appearance.shape[1],
    }
    return {"heads": rows, "heads_notes": notes}
