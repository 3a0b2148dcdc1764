"""The paper's orientation network (Choi, Lee, Zhang), exactly as described.

Input 3×32×32; conv 5×5×64 stride 2 + ReLU + LRN; the same again; FC 384 + ReLU;
FC 192 + ReLU; 8 logits. No pooling: the paper keeps spatial detail (where the head and
hands are). "SAME" padding gives 32 → 16 → 8, so the first FC sees 8·8·64 = 4,096
features and the whole net has 1,756,040 parameters (the paper's ≈ 1.76 M).
The LRN constants are those of the TensorFlow CIFAR-10 net that this design follows
(depth radius 4, bias 1, α = 0.001/9 per element, β = 0.75).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from facing.core.config import ModelConfig


def _lrn() -> nn.LocalResponseNorm:
    # torch divides alpha by the window size; TensorFlow does not: 0.001/9 · 9 = 0.001.
    return nn.LocalResponseNorm(size=9, alpha=0.001, beta=0.75, k=1.0)


class PaperNet(nn.Module):
    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__()
        cfg = config or ModelConfig()
        if cfg.input_size % 4:
            raise ValueError(f"input_size must be a multiple of 4, got {cfg.input_size}")
        side = cfg.input_size // 4
        self.features = nn.Sequential(
            nn.Conv2d(3, 64, kernel_size=5, stride=2, padding=2),
            nn.ReLU(inplace=True),
            _lrn(),
            nn.Conv2d(64, 64, kernel_size=5, stride=2, padding=2),
            nn.ReLU(inplace=True),
            _lrn(),
        )
        self.classifier = nn.Sequential(
            nn.Flatten(),
            nn.Linear(64 * side * side, 384),
            nn.ReLU(inplace=True),
            nn.Linear(384, 192),
            nn.ReLU(inplace=True),
            nn.Linear(192, cfg.num_classes),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits; softmax is applied by the loss in training and inside the exported graph."""
        logits: torch.Tensor = self.classifier(self.features(x))
        return logits


class WithSoftmax(nn.Module):
    """What is exported: class probabilities, so every ONNX consumer gets the same numbers.

    With ``mirror`` the net also sees each crop flipped left–right, and the two answers are
    averaged after mapping the flipped one's class k back to (8 − k) mod 8 (test-time
    mirroring: the same model, half the variance, twice the arithmetic).
    """

    def __init__(self, net: nn.Module, mirror: bool = False) -> None:
        super().__init__()
        self.net = net
        self.mirror = mirror
        self.mirrored_class: torch.Tensor
        self.register_buffer("mirrored_class", (8 - torch.arange(8)) % 8, persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        logits: torch.Tensor = self.net(x)
        probabilities = torch.softmax(logits, dim=1)
        if not self.mirror:
            return probabilities
        flipped = torch.softmax(self.net(torch.flip(x, dims=[3])), dim=1)
        return (probabilities + flipped[:, self.mirrored_class]) / 2


def build_net(config: ModelConfig, dropout: float = 0.0) -> nn.Module:
    """The net of a model config; ``dropout`` (training only) drops that share of each fully
    connected layer's outputs. Dropout has no weights, so a net trained with it exports, loads
    and serves as the paper's net does."""
    if config.architecture != "paper":
        raise ValueError(f"unknown architecture {config.architecture!r}")
    net = PaperNet(config)
    if dropout:
        for index in (2, 4):  # the ReLUs after FC 384 and FC 192
            net.classifier[index] = nn.Sequential(nn.ReLU(inplace=True), nn.Dropout(dropout))
    return net


def count_parameters(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


def load_checkpoint(path: Path) -> tuple[torch.nn.Module, ModelConfig, dict[str, Any]]:
    checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    config = ModelConfig.from_json(checkpoint["model_config"])
    net = build_net(config)
    net.load_state_dict(checkpoint["state_dict"])
    net.eval()
    return net, config, checkpoint.get("summary", {})
