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
from facing.model.head import head_features, leave_one_source_out

H1_ROUTE = "H1"
H1_DESCRIPTION = "H1: a perceptron over the landmarks (world, image, visibility, presence), the net's probabilities and the box"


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
    rows = [
        row(SERVED_ROUTE, scores(*classes_of_orientations(served), persons.label, persons.theta_deg, persons.sure), served_ms),
        row(H1_ROUTE, scores(*classes_and_angles(h1), persons.label, persons.theta_deg, persons.sure), None, H1_DESCRIPTION),
    ]
    return {"heads": rows, "heads_notes": {"persons": len(persons), "sources": len(set(persons.source)), "h1_folds_s": round(folds_s, 1)}}
