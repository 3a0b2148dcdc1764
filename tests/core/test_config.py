"""The model configuration that training, export and serving share."""

from __future__ import annotations

import pytest

from facing.core.config import ModelConfig
from facing.core.orientation import NUM_CLASSES


def test_the_config_round_trips_through_its_json() -> None:
    config = ModelConfig(input_size=48, crop_mode="square", test_time_mirror=True)
    assert ModelConfig.from_json(config.to_json()) == config
    assert config.num_classes == NUM_CLASSES == 8


@pytest.mark.parametrize("centres", [(0.0, 90.0, 180.0, 270.0), tuple(45.0 * k + 10 for k in range(8))])
def test_class_centres_other_than_the_conventions_are_refused(centres: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match="convention's 8 classes centred on 45k"):
        ModelConfig(class_centres_deg=centres)
    with pytest.raises(ValueError, match="docs/orientation.md"):
        ModelConfig.from_json(ModelConfig().to_json().replace('"class_centres_deg": [0.0, 45.0', '"class_centres_deg": [1.0, 45.0'))


def test_unknown_keys_are_refused() -> None:
    with pytest.raises(ValueError, match="unknown model config keys"):
        ModelConfig.from_json('{"architecture": "paper", "dropout": 0.5}')
