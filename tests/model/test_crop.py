from __future__ import annotations

import numpy as np
import pytest

from model.config import ModelConfig
from model.crop import crop_region, cut_crop, cut_crops, to_network_input


def gradient_image(height: int = 120, width: int = 160) -> np.ndarray:
    yy, xx = np.mgrid[0:height, 0:width]
    return np.stack([xx % 256, yy % 256, (xx + yy) % 256], axis=-1).astype(np.uint8)


@pytest.mark.parametrize("mode", ["square", "stretch"])
def test_crops_have_the_configured_size(mode: str) -> None:
    config = ModelConfig(crop_mode=mode)  # type: ignore[arg-type]
    crop = cut_crop(gradient_image(), (40, 20, 30, 80), config)
    assert crop.shape == (32, 32, 3) and crop.dtype == np.uint8


def test_square_crops_are_square_and_centred_on_the_box() -> None:
    x0, y0, x1, y1 = crop_region((40, 20, 30, 80), ModelConfig(crop_mode="square", crop_context=1.0))
    assert x1 - x0 == y1 - y0 == 80
    assert (x0 + x1) / 2 == pytest.approx(55) and (y0 + y1) / 2 == pytest.approx(60)


def test_stretch_crops_scale_the_box_by_the_context() -> None:
    x0, y0, x1, y1 = crop_region((40, 20, 30, 80), ModelConfig(crop_mode="stretch", crop_context=1.5))
    assert (x1 - x0, y1 - y0) == (45, 120)


def test_boxes_over_the_edge_repeat_edge_pixels() -> None:
    image = gradient_image()
    crop = cut_crop(image, (-20, -20, 40, 40), ModelConfig(crop_mode="stretch", crop_context=1.0))
    # The top-left quarter lies outside the frame and repeats pixel (0, 0).
    np.testing.assert_array_equal(crop[0, 0], image[0, 0])


def test_boxes_wholly_outside_are_refused() -> None:
    with pytest.raises(ValueError, match="outside"):
        cut_crop(gradient_image(), (500, 500, 20, 40), ModelConfig())


def test_no_boxes_gives_an_empty_batch() -> None:
    assert cut_crops(gradient_image(), np.zeros((0, 4)), ModelConfig()).shape == (0, 32, 32, 3)


def test_fixed_normalisation_gives_channels_first_input() -> None:
    config = ModelConfig(normalisation="fixed")
    crops = np.full((2, 32, 32, 3), 255, dtype=np.uint8)
    x = to_network_input(crops, config)
    assert x.shape == (2, 3, 32, 32) and x.dtype == np.float32
    np.testing.assert_allclose(x, (1.0 - 0.5) / 0.25)


def test_model_config_round_trips_through_json() -> None:
    config = ModelConfig(crop_mode="square", crop_context=1.3)
    assert ModelConfig.from_json(config.to_json()) == config
    with pytest.raises(ValueError, match="unknown"):
        ModelConfig.from_json('{"nonsense": 1}')


def test_per_image_normalisation_gives_each_crop_zero_mean_and_unit_variance() -> None:
    rng = np.random.default_rng(3)
    crops = rng.integers(0, 255, size=(3, 32, 32, 3), dtype=np.uint8)
    crops[1] //= 4  # a dark crop comes out like a bright one
    x = to_network_input(crops, ModelConfig(normalisation="per_image"))
    np.testing.assert_allclose(x.mean(axis=(1, 2, 3)), 0.0, atol=1e-5)
    np.testing.assert_allclose(x.std(axis=(1, 2, 3)), 1.0, atol=1e-4)
    flat = to_network_input(np.full((1, 32, 32, 3), 7, dtype=np.uint8), ModelConfig(normalisation="per_image"))
    assert np.all(np.isfinite(flat)) and np.all(flat == 0)
