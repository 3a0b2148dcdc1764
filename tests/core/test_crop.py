from __future__ import annotations

import tracemalloc

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.core.config import ModelConfig
from facing.core.crop import MAX_REGION_SCALE, crop_region, cut_crop, cut_crops, to_network_input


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


def test_a_box_wholly_outside_repeats_the_nearest_edge_pixel() -> None:
    # A tracked person's predicted box can drift past the edge; the crop is still defined.
    image = gradient_image()
    crop = cut_crop(image, (500, 500, 20, 40), ModelConfig())
    assert np.all(crop == image[-1, -1])


def reference_crop(image: np.ndarray, box: tuple[float, float, float, float], config: ModelConfig) -> np.ndarray:
    """The crop as the net was trained on it: the whole region padded by edge replication, then resized."""
    height, width = image.shape[:2]
    x0, y0, x1, y1 = crop_region(box, config)
    rows = np.clip(np.arange(y0, y1), 0, height - 1)
    cols = np.clip(np.arange(x0, x1), 0, width - 1)
    padded = image[rows][:, cols]
    return cv2.resize(padded, (config.input_size, config.input_size), interpolation=cv2.INTER_AREA)


# Boxes around a 160 × 120 image: inside, over an edge, beyond it; the region stays under the
# size at which crops are cut at the output's size, so they must match training's crops exactly.
ORDINARY_BOXES = st.tuples(st.floats(-150, 300), st.floats(-150, 250), st.floats(1, 120), st.floats(1, 120)).filter(
    lambda b: b[0] < 160 and b[1] < 120 and b[0] + b[2] > 0 and b[1] + b[3] > 0
)
ANY_FINITE = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(box=ORDINARY_BOXES, mode=st.sampled_from(["square", "stretch"]))
def test_ordinary_boxes_give_exactly_the_padded_and_resized_region(box: tuple[float, float, float, float], mode: str) -> None:
    config = ModelConfig(crop_mode=mode)  # type: ignore[arg-type]
    image = gradient_image()
    np.testing.assert_array_equal(cut_crop(image, box, config), reference_crop(image, box, config), err_msg=f"box {box}")


@settings(max_examples=300, deadline=None)
@given(
    box=st.tuples(ANY_FINITE, ANY_FINITE, ANY_FINITE, ANY_FINITE),
    mode=st.sampled_from(["square", "stretch"]),
    shape=st.sampled_from([(120, 160), (1, 1), (1, 300), (300, 2)]),
)
def test_any_finite_box_gives_a_crop_at_a_cost_bounded_by_the_image(
    box: tuple[float, float, float, float], mode: str, shape: tuple[int, int]
) -> None:
    config = ModelConfig(crop_mode=mode)  # type: ignore[arg-type]
    image = gradient_image(*shape)
    tracemalloc.start()
    try:
        crop = cut_crop(image, box, config)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert crop.shape == (32, 32, 3) and crop.dtype == np.uint8
    # The padded region is at most MAX_REGION_SCALE frames (or crops) in area; a little over for arrays' headers.
    bound = (MAX_REGION_SCALE + 1) * max(image.size, 32 * 32 * 3) + 64 * 1024
    assert peak <= bound, f"box {box} took {peak} bytes on a {shape} image; the bound is {bound}"


def test_a_box_far_bigger_than_the_frame_holds_the_frame_where_the_box_puts_it() -> None:
    image = gradient_image()
    # The frame is the box's top-left 1/8 × 1/8: the crop's top-left 4 × 4 pixels hold it, shrunk.
    crop = cut_crop(image, (0, 0, 160 * 8, 120 * 8), ModelConfig(crop_mode="stretch", crop_context=1.0))
    np.testing.assert_array_equal(crop[:4, :4], cv2.resize(image, (4, 4), interpolation=cv2.INTER_AREA))
    np.testing.assert_array_equal(crop[10, 10], crop[3, 3])  # beyond the frame: its (shrunk) corner, repeated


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
