"""The bundled orientation net in ONNX Runtime: latency and throughput at batch 1, 8 and 32."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from facing.bench.serving import percentile
from facing.core.classifier import OrientationClassifier
from facing.service.config.settings import load_settings


def bench_classifier(model_path: Path, repeats: int = 200) -> list[dict[str, Any]]:
    """ONNX Runtime latency and throughput of the bundled net on random crops, one thread."""
    classifier = OrientationClassifier.load(model_path)
    size = classifier.config.input_size
    rng = np.random.default_rng(0)
    rows = []
    for batch in (1, 8, 32):
        crops = rng.integers(0, 256, (batch, size, size, 3), dtype=np.uint8)
        for _ in range(20):
            classifier.classify(crops)
        times = []
        for _ in range(repeats):
            started = time.perf_counter()
            classifier.classify(crops)
            times.append((time.perf_counter() - started) * 1000)
        p50 = percentile(times, 50)
        rows.append(
            {
                "batch": batch,
                "p50_ms": round(p50, 3),
                "p99_ms": round(percentile(times, 99), 3),
                "ms_per_crop": round(p50 / batch, 3),
                "crops_per_s": round(1000 * batch / p50),
            }
        )
    return rows


def classifier_report() -> dict[str, Any]:
    """The table, and the served model it timed (whether it mirrors inside, which the heading states)."""
    settings = load_settings([])
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    model = {"path": str(settings.server.model_path), "test_time_mirror": classifier.config.test_time_mirror}
    return {"model": model, "classifier": bench_classifier(settings.server.model_path)}
