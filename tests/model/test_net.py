from __future__ import annotations

import torch

from facing.core.config import ModelConfig
from facing.model.net import PaperNet, count_parameters


def test_the_paper_net_has_its_parameter_count() -> None:
    # conv 3→64 (4,864) + conv 64→64 (102,464) + FC 4096→384 (1,573,248) + FC 384→192 (73,920) + FC 192→8 (1,544)
    assert count_parameters(PaperNet()) == 1_756_040


def test_the_paper_net_has_no_pooling_and_two_lrn_layers() -> None:
    layers = [type(m).__name__ for m in PaperNet().modules()]
    assert not any("Pool" in name for name in layers)
    assert layers.count("LocalResponseNorm") == 2 and layers.count("Conv2d") == 2 and layers.count("Linear") == 3


def test_the_paper_net_maps_a_batch_of_crops_to_eight_logits() -> None:
    net = PaperNet(ModelConfig())
    assert net(torch.zeros(5, 3, 32, 32)).shape == (5, 8)
