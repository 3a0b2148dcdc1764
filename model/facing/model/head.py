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

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from facing.model.train import circular_targets

LANDMARKS = 33
# BlazePose's landmarks with left and right swapped: nose; eyes (inner, centre, outer), ears, mouth;
# shoulders, elbows, wrists, pinkies, index fingers, thumbs, hips, knees, ankles, heels, toes.
MIRRORED_LANDMARKS = np.array([0, 4, 5, 6, 1, 2, 3, 8, 7, 10, 9] + [i + 1 if i % 2 else i - 1 for i in range(11, 33)])
MIRRORED_CLASSES = np.array([(8 - k) % 8 for k in range(8)])
# The layout of one person's features: world x, y, z; image x, y within the box; visibility.
WORLD, IMAGE, VISIBILITY = slice(0, 99), slice(99, 165), slice(165, 198)
PRESENCE, NET, BOX = 198, slice(199, 207), slice(207, 209)
FEATURES = 209


def head_features(
    world: NDArray[np.floating],
    image_xy: NDArray[np.floating],
    visibility: NDArray[np.floating],
    presence: float,
    net_probabilities: NDArray[np.floating],
    box: Sequence[float],
) -> NDArray[np.float32]:
    """One person's features: the world landmarks (metres, hips at the origin, x right), the image
    landmarks in the box's own frame (0…1 across and down), their visibility, the presence, the
    net's probabilities, and the box's height (log of pixels over 100) and aspect (width / height)."""
    x, y, w, h = (float(v) for v in box)
    inside = (np.asarray(image_xy, dtype=np.float64) - [x, y]) / [max(w, 1.0), max(h, 1.0)]
    return np.concatenate(
        [
            np.asarray(world, dtype=np.float64).reshape(-1),
            inside.reshape(-1),
            np.asarray(visibility, dtype=np.float64).reshape(-1),
            [float(presence)],
            np.asarray(net_probabilities, dtype=np.float64).reshape(-1),
            [np.log(max(h, 1.0) / 100.0), w / max(h, 1.0)],
        ]
    ).astype(np.float32)


def mirror_features(features: NDArray[np.float32]) -> NDArray[np.float32]:
    """The features the same person would give seen in a mirror (rows of ``features``)."""
    out = np.array(features, dtype=np.float32, copy=True)
    n = len(out)
    world = out[:, WORLD].reshape(n, LANDMARKS, 3)[:, MIRRORED_LANDMARKS].copy()
    world[:, :, 0] *= -1.0
    image = out[:, IMAGE].reshape(n, LANDMARKS, 2)[:, MIRRORED_LANDMARKS].copy()
    image[:, :, 0] = 1.0 - image[:, :, 0]
    out[:, WORLD] = world.reshape(n, -1)
    out[:, IMAGE] = image.reshape(n, -1)
    out[:, VISIBILITY] = out[:, VISIBILITY][:, MIRRORED_LANDMARKS]
    out[:, NET] = out[:, NET][:, MIRRORED_CLASSES]
    return out


class HeadNet(nn.Module):
    """Issue 37's head: standardised features (H1's, or more: H3 adds appearance), one hidden layer, eight logits."""

    mean: torch.Tensor
    scale: torch.Tensor

    def __init__(self, mean: NDArray[np.float32], scale: NDArray[np.float32], hidden: int = 64) -> None:
        super().__init__()
        self.register_buffer("mean", torch.from_numpy(np.asarray(mean, dtype=np.float32)))
        self.register_buffer("scale", torch.from_numpy(np.asarray(scale, dtype=np.float32)))
        self.layers = nn.Sequential(nn.Linear(len(mean), hidden), nn.ReLU(), nn.Linear(hidden, 8))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        logits: torch.Tensor = self.layers((features - self.mean) / self.scale)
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


def train_head(
    features: NDArray[np.float32],
    theta_deg: NDArray[np.floating],
    training: HeadTraining = HeadTraining(),
    mirrored: NDArray[np.float32] | None = None,
) -> HeadNet:
    """A head trained on these people, half of each batch mirrored: ``mirrored`` holds each person's
    features seen in a mirror (by default ``mirror_features``, which knows H1's layout; appearance
    features must come from the flipped image itself)."""
    generator = torch.Generator().manual_seed(training.seed)
    torch.manual_seed(training.seed)
    mirrored = mirror_features(features) if mirrored is None else mirrored
    both = np.concatenate([features, mirrored])
    scale = both.std(axis=0)
    net = HeadNet(both.mean(axis=0), np.where(scale > 1e-6, scale, 1.0).astype(np.float32), training.hidden)
    optimiser = torch.optim.Adam(net.parameters(), lr=training.learning_rate, weight_decay=training.weight_decay)
    plain, mirrored_t = torch.from_numpy(features), torch.from_numpy(np.ascontiguousarray(mirrored))
    theta = torch.as_tensor(np.asarray(theta_deg, dtype=np.float32))
    centres = torch.arange(8, dtype=torch.float32) * 45.0
    net.train()
    for _ in range(training.epochs):
        order = torch.randperm(len(plain), generator=generator)
        for start in range(0, len(order), training.batch):
            index = order[start : start + training.batch]
            flip = torch.rand(len(index), generator=generator) < 0.5
            inputs = torch.where(flip[:, None], mirrored_t[index], plain[index])
            targets = circular_targets(torch.where(flip, (360.0 - theta[index]) % 360.0, theta[index]), centres, training.sigma_deg)
            loss = nn.functional.cross_entropy(net(inputs), targets)  # soft targets: their cross-entropy
            optimiser.zero_grad()
            torch.autograd.backward(loss)
            optimiser.step()
    return net


@torch.no_grad()
def head_probabilities(net: HeadNet, features: NDArray[np.float32]) -> NDArray[np.float64]:
    net.eval()
    return torch.softmax(net(torch.from_numpy(np.asarray(features, dtype=np.float32))), dim=1).numpy().astype(np.float64)


Train = Callable[[NDArray[np.float32], NDArray[np.floating], NDArray[np.float32]], HeadNet]


def train_default(features: NDArray[np.float32], theta_deg: NDArray[np.floating], mirrored: NDArray[np.float32]) -> HeadNet:
    return train_head(features, theta_deg, HeadTraining(), mirrored)


def leave_one_source_out(
    features: NDArray[np.float32],
    theta_deg: NDArray[np.floating],
    sources: Sequence[str],
    train: Train = train_default,
    mirrored: NDArray[np.float32] | None = None,
) -> NDArray[np.float64]:
    """Each person's probabilities from the head trained on every source but their own."""
    names = np.asarray(sources)
    mirrored = mirror_features(features) if mirrored is None else mirrored
    out = np.zeros((len(features), 8), dtype=np.float64)
    for source in dict.fromkeys(sources):
        held_out = names == source
        net = train(features[~held_out], np.asarray(theta_deg)[~held_out], mirrored[~held_out])
        out[held_out] = head_probabilities(net, features[held_out])
    return out
