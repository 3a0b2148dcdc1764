"""The execution-provider benchmark: rows that compare a provider with itself agree wholly. (A frame's
people in one pass: tests/bench/test_precision.py.)"""

from __future__ import annotations

import pytest

from facing.bench import providers
from facing.bench.render import providers_section

pytestmark = pytest.mark.slow


def test_the_cpu_provider_agrees_with_itself() -> None:
    (row,) = providers.measure(["cpu"], providers.frames()[:3])
    assert row["provider"] == "cpu" and row["persons"] > 0 and row["same_people"] == 1.0 and row["same_class"] == 1.0
    assert row["theta_shift_max_deg"] == 0.0 and row["total_ms_p50"] > 0
    text = providers_section({"providers": [row], "providers_command": "x", "providers_date": "d"})
    assert "| cpu |" in text and "Made by `x` on d." in text


def test_movenet_multipose_takes_no_batch_so_its_refined_crops_stay_a_pass_each() -> None:
    """The README's reason for one refining pass per person: the graph itself reshapes to batch 1."""
    import numpy as np
    import onnxruntime as ort

    from facing.service.perception.bundled import BUNDLED_MOVENET
    from facing.service.perception.detectors.movenet import CROP_SIZE

    session = ort.InferenceSession(providers.with_free_batch(BUNDLED_MOVENET), providers=["CPUExecutionProvider"])
    crops = np.zeros((3, CROP_SIZE, CROP_SIZE, 3), dtype=np.int32)
    assert session.run(None, {"input": crops[:1]})[0].shape == (1, 6, 56)
    with pytest.raises(Exception, match="cannot be reshaped"):
        session.run(None, {"input": crops})
