"""ONNX Runtime against torch: the exported graph computes what the net computes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from facing.core.config import METADATA_KEY, ModelConfig
from facing.model.export import INPUT_NAME, OUTPUT_NAME, export_onnx
from facing.model.net import PaperNet


def test_onnx_runtime_matches_torch_on_fresh_random_inputs(tmp_path: Path) -> None:
    torch.manual_seed(1)
    config = ModelConfig()
    net = PaperNet(config).eval()
    path = tmp_path / "net.onnx"
    export_onnx(net, config, path, {"facing.metrics": json.dumps({"val": {"top1": 0.5}})})

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(7)
    for batch in (1, 3, 64):  # the batch axis is dynamic
        x = rng.normal(0.0, 1.5, size=(batch, 3, 32, 32)).astype(np.float32)
        got = session.run([OUTPUT_NAME], {INPUT_NAME: x})[0]
        with torch.no_grad():
            want = torch.softmax(net(torch.from_numpy(x)), dim=1).numpy()
        assert got.shape == (batch, 8)
        assert np.max(np.abs(got - want)) <= 1e-5
        np.testing.assert_array_equal(got.argmax(1), want.argmax(1))

    meta = session.get_modelmeta().custom_metadata_map
    assert ModelConfig.from_json(meta[METADATA_KEY]) == config
    assert json.loads(meta["facing.metrics"])["val"]["top1"] == 0.5


def test_test_time_mirroring_is_inside_the_graph_and_mirror_symmetric(tmp_path: Path) -> None:
    torch.manual_seed(2)
    config = ModelConfig(test_time_mirror=True)
    net = PaperNet(config).eval()
    path = tmp_path / "mirrored.onnx"
    export_onnx(net, config, path, {})
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    x = np.random.default_rng(3).normal(size=(4, 3, 32, 32)).astype(np.float32)
    got = session.run([OUTPUT_NAME], {INPUT_NAME: x})[0]
    flipped = session.run([OUTPUT_NAME], {INPUT_NAME: np.ascontiguousarray(x[:, :, :, ::-1])})[0]
    # A mirrored crop's answer is the mirror of the crop's answer.
    np.testing.assert_allclose(flipped, got[:, (8 - np.arange(8)) % 8], atol=1e-6)
    with torch.no_grad():
        plain = torch.softmax(net(torch.from_numpy(x)), dim=1).numpy()
    assert np.max(np.abs(got - plain)) > 1e-4  # it is not the plain net
    np.testing.assert_allclose(got.sum(axis=1), 1.0, atol=1e-5)
