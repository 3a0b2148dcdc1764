"""The precision benchmark: calibration never shows a network a person outside the PETS train split,
its variants are real models the service loads, and its bundling verdict follows the gates."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest

from facing.bench import precision
from facing.core.classifier import OrientationClassifier
from facing.core.onnx_sessions import open_session
from facing.model import pets


def test_float16_stored_weights_unfold_into_the_same_network(tmp_path: Path) -> None:
    path = precision.bundled_paths()["landmarks"]
    unfolded = tmp_path / "float32.onnx"
    onnx.save(precision.float32_weights(onnx.load(str(path))), str(unfolded))
    assert not any(node.op_type == "Cast" for node in onnx.load(str(unfolded)).graph.node if node.input[0].endswith("_float16"))
    image = np.random.default_rng(0).random((1, 256, 256, 3), dtype=np.float32)
    original, folded = open_session(path), open_session(unfolded)
    name = original.get_inputs()[0].name
    for a, b in zip(original.run(None, {name: image}), folded.run(None, {name: image})):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5)


ROW = {key: 0.9 for key in precision.GATED}


def test_a_variant_holds_within_half_a_point_of_every_gated_figure_and_not_beyond() -> None:
    assert precision.holds({**ROW, "top1_of_found": 0.905}, ROW)
    assert not precision.holds({**ROW, "pets_recall": 0.894}, ROW)
    assert not precision.holds({**ROW, "pets_val_top1_of_found_camera_given": 0.91}, ROW)  # better counts too: the answers moved


def test_the_verdict_bundles_the_fastest_variant_that_is_faster_and_holds() -> None:
    times = {"fp32": 10.0, "fp16": 12.0, "int8": 8.0, "int8-conv": 9.0}
    speed = [{"network": n, "variant": v, "batch_1_ms": ms} for n in precision.NETWORKS for v, ms in times.items()]
    setups = precision.accuracy_setups({n: {v: Path(f"{n}-{v}.onnx") for v in times} for n in precision.NETWORKS}, speed)
    assert set(setups) == {"fp32"} | {f"{n}-{v}" for n in precision.NETWORKS for v in ("int8", "int8-conv")}  # fp16 is slower
    accuracy = [{"settings": "fp32", **ROW}, {"settings": "detector-int8", **ROW, "pets_precision": 0.88, "route_speed_up": 1.2}]
    accuracy += [
        {"settings": f"{n}-{v}", **ROW, "route_speed_up": 1.01 if n == "orientation" else 1.25}
        for n in precision.NETWORKS
        for v in ("int8", "int8-conv")
        if f"{n}-{v}" != "detector-int8"
    ]
    verdicts = {(v["network"], v["variant"]): v for v in precision.verdicts(speed, accuracy)}
    assert not verdicts["detector", "int8"]["answers_hold"] and verdicts["detector", "int8"]["worst_gated_shift_points"] == 2.0
    assert verdicts["detector", "int8-conv"]["bundle"] and not verdicts["detector", "int8"]["bundle"]
    assert verdicts["landmarks", "int8"]["bundle"] and not verdicts["landmarks", "int8-conv"]["bundle"]  # the faster of two that hold
    assert verdicts["landmarks", "int8"]["route_speed_up"] == 1.25
    assert not verdicts["orientation", "int8"]["bundle"]  # faster alone, but the route is not 5 % faster with it
    assert verdicts["orientation", "fp16"] == {
        "network": "orientation", "variant": "fp16", "speed_up": 0.83, "faster": False, "route_speed_up": None,
        "answers_hold": None, "worst_gated_shift_points": None, "bundle": False,
    }  # fmt: skip


@pytest.mark.slow
def test_calibration_frames_paint_out_everyone_but_the_train_persons() -> None:
    (frame,) = precision.painted_train_frames(1)
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    train = pets.split_labels(pets.load_labels(), "train")
    number = int(np.unique(train.frame)[0])
    others = (gt.frame == number) & ~np.isin(gt.person, pets.TRAIN_PERSONS)
    for x, y, w, h in gt.box[others]:
        inside = frame[max(int(y), 0) : int(y + h), max(int(x), 0) : int(x + w)]
        if inside.size:
            assert (inside == inside.reshape(-1, 3)[0]).all(), "a person outside the train split is still in a calibration frame"
    untouched = pets.read_frames(pets.default_video_path(), {number})[number]
    assert (frame != untouched).any() == bool(others.any())


@pytest.mark.slow
def test_the_variants_are_models_the_service_loads_and_the_int8_net_mostly_agrees(tmp_path: Path) -> None:
    feeds = precision.calibration_feeds(synthetic=8, frames=2)
    assert all(feeds[network] for network in precision.NETWORKS)
    paths = precision.make_variants(tmp_path, feeds)
    (feed, *_) = feeds["orientation"]  # the PETS crops of the first calibration frame, as the net takes them
    bundled = OrientationClassifier.load(paths["orientation"]["fp32"]).session.run(None, feed)[0].argmax(1)
    for variant in ("fp16", "int8", "int8-conv"):
        loaded = OrientationClassifier.load(paths["orientation"][variant])  # the model config travels in the metadata
        agree = np.mean(loaded.session.run(None, feed)[0].argmax(1) == bundled)
        assert agree >= 0.75, f"{variant}: {agree}"
    rows = precision.speed_rows(paths, feeds)
    assert {(r["network"], r["variant"]) for r in rows} == {(n, v) for n in precision.NETWORKS for v in precision.VARIANTS}
    assert all(r["batch_1_ms"] > 0 for r in rows)
    assert all(r["same_answers_batched"] for r in rows if r["network"] != "detector")
