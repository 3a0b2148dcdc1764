"""A learned orientation head over what the served route computes, chosen by leave-one-source-out.

The inputs are one person's 3D landmarks (world and image, visibility, presence), the net's eight
probabilities and the box's size (``head_features``); the output is eight class probabilities, whose
circular mean is the continuous θ. Training mirrors half of each batch as ``facing train`` does: the
image flips left–right, so the world and image landmarks flip in x with their left and right swapped,
the net's classes map k ↔ (8 − k) mod 8 and θ ↔ 360° − θ (``../shared/docs/orientation.md``).

``leave_one_source_out`` trains a head for each source on every other source and answers for the
one left out: the rule issue 37's variants are chosen by (``docs/variants.md``).
"""

from __future__ import annotations

import multiprocessing
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from facing.core.head_inputs import CROP_HEIGHT, CROP_WIDTH, crop_input, mirror_features
from facing.core.orientation import angle_to_class, mirror_class
from facing.model.export import write_metadata
from facing.model.train import circular_targets


def crop_tensor(crops: NDArray[np.uint8]) -> torch.Tensor:
    """N × H × W × 3 RGB bytes as the head's N × 3 × H × W input in 0…1."""
    return torch.from_numpy(crop_input(crops))


@dataclass(frozen=True)
class HeadInputs:
    """What a head sees of each person: the features (rows), the same person's features seen in a
    mirror, and for H2 the crops (N × ``CROP_HEIGHT`` × ``CROP_WIDTH`` × 3 RGB; the mirror's is the crop
    flipped left–right)."""

    features: NDArray[np.float32]
    mirrored: NDArray[np.float32]
    crops: NDArray[np.uint8] | None = None

    @classmethod
    def of(cls, features: NDArray[np.float32], crops: NDArray[np.uint8] | None = None) -> HeadInputs:
        """H1's inputs (whose mirror ``mirror_features`` knows), with crops for H2 where given."""
        return cls(features, mirror_features(features), crops)

    def __len__(self) -> int:
        return len(self.features)

    def subset(self, index: NDArray[np.bool_] | NDArray[np.int64]) -> HeadInputs:
        return HeadInputs(self.features[index], self.mirrored[index], None if self.crops is None else self.crops[index])


class HeadNet(nn.Module):
    """Issue 37's head: standardised features (H1's, or more: H3 adds the landmark model's), and for
    H2 the crop through three 3 × 3 stride-2 convolutions of 16, 32 and 64 channels with global
    average pooling; one hidden layer; eight logits."""

    mean: torch.Tensor
    scale: torch.Tensor

    def __init__(self, mean: NDArray[np.float32], scale: NDArray[np.float32], hidden: int = 64, appearance: bool = False) -> None:
        super().__init__()
        self.register_buffer("mean", torch.from_numpy(np.asarray(mean, dtype=np.float32)))
        self.register_buffer("scale", torch.from_numpy(np.asarray(scale, dtype=np.float32)))
        self.appearance = appearance
        self.cnn = (
            nn.Sequential(
                nn.Conv2d(3, 16, 3, stride=2, padding=1),
                nn.ReLU(),
                nn.Conv2d(16, 32, 3, stride=2, padding=1),
                nn.ReLU(),
                nn.Conv2d(32, 64, 3, stride=2, padding=1),
                nn.ReLU(),
                nn.AdaptiveAvgPool2d(1),
                nn.Flatten(),
            )
            if appearance
            else None
        )
        self.layers = nn.Sequential(nn.Linear(len(mean) + (64 if appearance else 0), hidden), nn.ReLU(), nn.Linear(hidden, 8))

    def forward(self, features: torch.Tensor, crops: torch.Tensor | None = None) -> torch.Tensor:
        inputs = (features - self.mean) / self.scale
        if self.cnn is not None:
            if crops is None:
                raise ValueError("an appearance head needs the crops")
            inputs = torch.cat([inputs, self.cnn(crops - 0.5)], dim=1)
        logits: torch.Tensor = self.layers(inputs)
        return logits


@dataclass(frozen=True)
class HeadTraining:
    """What docs/variants.md declares for every fold: nothing here is tuned per fold or on the dev set."""

    epochs: int = 60
    batch: int = 64
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    sigma_deg: float = 20.0
    hidden: int = 64
    seed: int = 0
    uniform_prior: bool = False  # H1w: each person weighed by 1 / their class's share (mirror included)


def uniform_prior_weights(theta_deg: NDArray[np.floating]) -> NDArray[np.float32]:
    """Each person's weight that makes every class weigh the same in the loss, averaging to 1.

    A class's share is taken with its mirror's (k and (8 − k) mod 8), as training sees each person
    mirrored half the time: the weight is then the same whether or not a batch flips the person."""
    classes = angle_to_class(theta_deg)
    counts = np.bincount(classes, minlength=8).astype(np.float64)
    seen = 0.5 * (counts + counts[mirror_class(np.arange(8))])
    weights = 1.0 / seen[classes]
    normalised: NDArray[np.float32] = (weights / weights.mean()).astype(np.float32)
    return normalised


def train_head(inputs: HeadInputs, theta_deg: NDArray[np.floating], training: HeadTraining = HeadTraining()) -> HeadNet:
    """A head trained on these people, half of each batch mirrored (the mirrored features, and the
    crop flipped left–right where the head sees crops)."""
    generator = torch.Generator().manual_seed(training.seed)
    torch.manual_seed(training.seed)
    both = np.concatenate([inputs.features, inputs.mirrored])
    scale = both.std(axis=0)
    appearance = inputs.crops is not None
    net = HeadNet(both.mean(axis=0), np.where(scale > 1e-6, scale, 1.0).astype(np.float32), training.hidden, appearance)
    optimiser = torch.optim.Adam(net.parameters(), lr=training.learning_rate, weight_decay=training.weight_decay)
    plain, mirrored = torch.from_numpy(inputs.features), torch.from_numpy(np.ascontiguousarray(inputs.mirrored))
    crops = None if inputs.crops is None else crop_tensor(inputs.crops)
    theta = torch.as_tensor(np.asarray(theta_deg, dtype=np.float32))
    weights = torch.from_numpy(uniform_prior_weights(theta_deg)) if training.uniform_prior else torch.ones(len(theta))
    centres = torch.arange(8, dtype=torch.float32) * 45.0
    net.train()
    for _ in range(training.epochs):
        order = torch.randperm(len(plain), generator=generator)
        for start in range(0, len(order), training.batch):
            index = order[start : start + training.batch]
            flip = torch.rand(len(index), generator=generator) < 0.5
            features = torch.where(flip[:, None], mirrored[index], plain[index])
            batch_crops = None
            if crops is not None:
                batch_crops = torch.where(flip[:, None, None, None], crops[index].flip(3), crops[index])
            targets = circular_targets(torch.where(flip, (360.0 - theta[index]) % 360.0, theta[index]), centres, training.sigma_deg)
            # soft targets: their cross-entropy, each person's weighed
            loss = (nn.functional.cross_entropy(net(features, batch_crops), targets, reduction="none") * weights[index]).mean()
            optimiser.zero_grad()
            torch.autograd.backward(loss)
            optimiser.step()
    return net


@torch.no_grad()
def head_probabilities(net: HeadNet, features: NDArray[np.float32], crops: NDArray[np.uint8] | None = None) -> NDArray[np.float64]:
    net.eval()
    logits = net(torch.from_numpy(np.asarray(features, dtype=np.float32)), None if crops is None else crop_tensor(crops))
    return torch.softmax(logits, dim=1).numpy().astype(np.float64)


Train = Callable[[HeadInputs, NDArray[np.floating]], HeadNet]


def train_default(inputs: HeadInputs, theta_deg: NDArray[np.floating]) -> HeadNet:
    return train_head(inputs, theta_deg, HeadTraining())


def train_uniform_prior(inputs: HeadInputs, theta_deg: NDArray[np.floating]) -> HeadNet:
    """H1w's training (docs/variants.md), module-level so that the folds' processes can run it."""
    return train_head(inputs, theta_deg, HeadTraining(uniform_prior=True))


# A worker process's copy of the set, sent once when it starts rather than with each fold.
_WORKER: dict[str, object] = {}


def _start_worker(inputs: HeadInputs, theta_deg: NDArray[np.floating], names: NDArray[np.str_], train: Train) -> None:
    torch.set_num_threads(1)  # one core a fold: the folds run side by side
    _WORKER.update(inputs=inputs, theta=theta_deg, names=names, train=train)


def _fold(source: str) -> tuple[str, NDArray[np.float64]]:
    inputs, theta, names, train = (_WORKER[k] for k in ("inputs", "theta", "names", "train"))
    assert isinstance(inputs, HeadInputs) and isinstance(names, np.ndarray) and isinstance(theta, np.ndarray) and callable(train)
    return source, answer_left_out(inputs, theta, names, source, train)


def answer_left_out(
    inputs: HeadInputs, theta_deg: NDArray[np.floating], names: NDArray[np.str_], source: str, train: Train
) -> NDArray[np.float64]:
    """The probabilities for ``source``'s people of a head trained on every other source."""
    held_out = names == source
    net = train(inputs.subset(~held_out), np.asarray(theta_deg)[~held_out])
    left = inputs.subset(held_out)
    return head_probabilities(net, left.features, left.crops)


def leave_one_source_out(
    inputs: HeadInputs,
    theta_deg: NDArray[np.floating],
    sources: Sequence[str],
    train: Train = train_default,
    workers: int = 1,
) -> NDArray[np.float64]:
    """Each person's probabilities from the head trained on every source but their own; with
    ``workers`` > 1 the folds run in that many processes (``train`` must then be a module-level function)."""
    names = np.asarray(sources)
    theta = np.asarray(theta_deg, dtype=np.float64)
    out = np.zeros((len(inputs), 8), dtype=np.float64)
    order = list(dict.fromkeys(sources))
    if workers <= 1:
        for source in order:
            out[names == source] = answer_left_out(inputs, theta, names, source, train)
        return out
    context = multiprocessing.get_context("spawn")  # a forked torch can hang on its own thread pool
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker, initargs=(inputs, theta, names, train)) as pool:
        for source, probabilities in pool.map(_fold, order):
            out[names == source] = probabilities
    return out


class HeadWithSoftmax(nn.Module):
    """The head as the service runs it: probabilities out."""

    def __init__(self, net: HeadNet) -> None:
        super().__init__()
        self.net = net

    def forward(self, features: torch.Tensor, crops: torch.Tensor | None = None) -> torch.Tensor:
        return torch.softmax(self.net(features, crops), dim=1)


def export_head_onnx(net: HeadNet, path: Path, metadata: dict[str, str]) -> None:
    """Write ``net`` as the ONNX graph the service's ``OrientationHead`` loads: ``features`` (N × F)
    and, for an appearance head, ``crops`` (N × 3 × 128 × 64 in 0…1) in, ``probabilities`` (N × 8) out."""
    wrapped = HeadWithSoftmax(net).eval()
    features = torch.zeros(1, len(net.mean))
    names = ["features"]
    example: tuple[torch.Tensor, ...] = (features,)
    if net.appearance:
        example = (features, torch.zeros(1, 3, CROP_HEIGHT, CROP_WIDTH))
        names.append("crops")
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the TorchScript exporter; the parity test guards the graph
        torch.onnx.export(
            wrapped,
            example,
            str(path),
            input_names=names,
            output_names=["probabilities"],
            dynamic_axes={name: {0: "batch"} for name in [*names, "probabilities"]},
            opset_version=17,
            dynamo=False,
        )
    write_metadata(path, metadata)
