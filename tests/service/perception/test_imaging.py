from __future__ import annotations

import io
import time

import numpy as np
import pytest
from PIL import Image

from facing.core.errors import EmptyBody, ImageTooLarge, InvalidImage, UnsupportedMediaType
from facing.service.perception.imaging import decode_image
from tests.service.perception.crafted import png_of_zeros


def encode(array: np.ndarray, fmt: str) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(array).save(buffer, format=fmt)
    return buffer.getvalue()


@pytest.fixture
def picture() -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 255, size=(48, 64, 3), dtype=np.uint8)


def test_png_decodes_losslessly_to_rgb(picture: np.ndarray) -> None:
    np.testing.assert_array_equal(decode_image(encode(picture, "PNG"), 10_000), picture)


def test_jpeg_decodes_to_rgb_of_its_size(picture: np.ndarray) -> None:
    decoded = decode_image(encode(picture, "JPEG"), 10_000)
    assert decoded.shape == (48, 64, 3) and decoded.dtype == np.uint8


def test_grey_and_rgba_images_become_rgb(picture: np.ndarray) -> None:
    assert decode_image(encode(picture[..., 0], "PNG"), 10_000).shape == (48, 64, 3)
    rgba = np.concatenate([picture, np.full((48, 64, 1), 255, np.uint8)], axis=2)
    assert decode_image(encode(rgba, "PNG"), 10_000).shape == (48, 64, 3)


def test_empty_bodies_are_refused() -> None:
    with pytest.raises(EmptyBody):
        decode_image(b"", 10_000)


def test_other_formats_are_refused(picture: np.ndarray) -> None:
    with pytest.raises(UnsupportedMediaType):
        decode_image(encode(picture, "BMP"), 10_000)
    with pytest.raises(UnsupportedMediaType):
        decode_image(b"hello, world", 10_000)


@pytest.mark.parametrize("fmt", ["PNG", "JPEG"])
def test_truncated_images_are_refused(picture: np.ndarray, fmt: str) -> None:
    data = encode(picture, fmt)
    with pytest.raises(InvalidImage, match="truncated or corrupt"):
        decode_image(data[: len(data) // 2], 10_000)


def test_a_header_claiming_too_many_pixels_is_refused_before_decoding() -> None:
    # A 20000×20000 PNG of zeros compresses to 49 kB: a decompression bomb of 400 MB (1.2 GB as RGB).
    big = png_of_zeros(20000, 20000)
    assert len(big) < 100_000
    started = time.perf_counter()
    with pytest.raises(ImageTooLarge, match="limit"):
        decode_image(big, 1_000_000)
    assert time.perf_counter() - started < 0.5  # decoding it would take seconds


def test_the_size_is_checked_before_a_pixel_is_decoded() -> None:
    # The header alone, no pixel data: a check made after decoding would find it truncated instead.
    with pytest.raises(ImageTooLarge, match="5000×5000"):
        decode_image(png_of_zeros(5000, 5000, with_data=False), 1_000_000)
