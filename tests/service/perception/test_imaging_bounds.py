"""The decoding bounds read from the header: the longest side, a JPEG's scans and the data its size
needs, and the marker walker that reads them, on real camera-style JPEGs and crafted ones."""

from __future__ import annotations

import io
import time

import cv2
import numpy as np
import pytest
from PIL import Image

from facing.core.errors import ImageTooLarge, InvalidImage
from facing.service.perception.imaging import decode_image, image_size, jpeg_layout
from tests.service.perception.crafted import jpeg, jpeg_claiming, jpeg_with_repeated_scans, png_of_zeros

MAX_PIXELS = 4096 * 4096


def camera_frame(height: int = 480, width: int = 640) -> np.ndarray:
    """Texture like a camera's: noise over gradients, so the coded data is not trivially small."""
    rng = np.random.default_rng(1)
    ramp = np.linspace(0, 200, width, dtype=np.float32)[None, :, None]
    return np.clip(ramp + rng.normal(0, 25, (height, width, 3)), 0, 255).astype(np.uint8)


def pillow_jpeg(array: np.ndarray, **options: object) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(array).save(buffer, format="JPEG", **options)
    return buffer.getvalue()


CAMERA_JPEGS = {
    "pillow baseline 4:2:0": lambda: pillow_jpeg(camera_frame()),
    "pillow baseline 4:4:4": lambda: pillow_jpeg(camera_frame(), subsampling=0, quality=95),
    "pillow progressive": lambda: pillow_jpeg(camera_frame(), progressive=True),
    "pillow progressive optimised": lambda: pillow_jpeg(camera_frame(), progressive=True, optimize=True),
    "pillow with EXIF": lambda: pillow_jpeg(camera_frame(), exif=Image.Exif().tobytes()),
    "opencv baseline": lambda: cv2.imencode(".jpg", camera_frame())[1].tobytes(),
    "opencv progressive, restart markers": lambda: cv2.imencode(
        ".jpg", camera_frame(), [cv2.IMWRITE_JPEG_PROGRESSIVE, 1, cv2.IMWRITE_JPEG_RST_INTERVAL, 4]
    )[1].tobytes(),
    "opencv 1080p": lambda: cv2.imencode(".jpg", camera_frame(1080, 1920))[1].tobytes(),
    "grey 4096 × 4096 progressive": lambda: jpeg(4096, 4096, progressive=True),
}


@pytest.mark.parametrize("name", CAMERA_JPEGS)
def test_the_walker_reads_real_jpegs_and_they_decode(name: str) -> None:
    data = CAMERA_JPEGS[name]()
    layout = jpeg_layout(data)
    decoded = decode_image(data, MAX_PIXELS)
    assert (layout.width, layout.height) == (decoded.shape[1], decoded.shape[0])
    assert 1 <= layout.scans <= 12 and not layout.arithmetic
    assert 0 < layout.coded_bytes < len(data)


def test_the_walker_counts_progressive_scans_and_skips_what_follows_the_end() -> None:
    data = pillow_jpeg(camera_frame(), progressive=True)
    assert jpeg_layout(data).scans == 10  # libjpeg's default progression
    assert jpeg_layout(data + b"trailing bytes a phone appends").scans == 10


def test_a_jpeg_with_more_scans_than_a_camera_writes_is_refused_before_decoding() -> None:
    data = jpeg_with_repeated_scans(1000)
    assert len(data) < 150_000 and jpeg_layout(data).scans == 1005
    started = time.perf_counter()
    with pytest.raises(ImageTooLarge, match="1005 scans; at most 32"):
        decode_image(data, MAX_PIXELS)
    assert time.perf_counter() - started < 0.5  # decoding it takes about 20 s
    assert decode_image(jpeg_with_repeated_scans(20, side=256), MAX_PIXELS).shape == (256, 256, 3)  # 25 scans: allowed
    with pytest.raises(ImageTooLarge, match="25 scans; at most 10"):
        decode_image(jpeg_with_repeated_scans(20, side=256), MAX_PIXELS, max_jpeg_scans=10)


def test_a_jpeg_far_too_short_for_its_size_is_refused_as_corrupt() -> None:
    data = jpeg_claiming(4096, 4096)
    assert len(data) < 700
    with pytest.raises(InvalidImage, match="4096×4096, which takes at least 32768 bytes.*truncated or corrupt"):
        decode_image(data, MAX_PIXELS)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (png_of_zeros(1, 1 << 24), "1×16777216; its longest side may be at most 8192"),
        (png_of_zeros(32767, 1), "32767×1; its longest side may be at most 8192"),
        (png_of_zeros(1 << 24, 1, with_data=False), "16777216×1; its longest side"),
        (jpeg_claiming(32767, 1), "32767×1; its longest side"),
    ],
    ids=["1 × 16M PNG", "32767 × 1 PNG", "16M × 1 PNG header", "32767 × 1 JPEG"],
)
def test_a_side_too_long_is_refused_from_the_header(data: bytes, match: str) -> None:
    with pytest.raises(ImageTooLarge, match=match):
        decode_image(data, MAX_PIXELS)
    with pytest.raises(ImageTooLarge, match=match):
        image_size(data, MAX_PIXELS)


def test_image_size_reads_the_header_only() -> None:
    assert image_size(png_of_zeros(300, 200, with_data=False), MAX_PIXELS) == (300, 200)
    assert image_size(pillow_jpeg(camera_frame()), MAX_PIXELS) == (640, 480)


@pytest.mark.parametrize(
    "data",
    [
        b"\xff\xd8\xff\xe0\x00\x01",  # a segment length under 2
        b"\xff\xd8\xff\xda\x00\x02\x00\x00\xff\xd9",  # a scan before any frame header
        b"\xff\xd8\xff\xe0\x00\x04ab\xff\xd9",  # no frame header at all
        jpeg(16, 16)[:-2].replace(b"\xff\xda", b"\xff\xd8", 1),  # a second SOI where the scan was
    ],
    ids=["short length", "scan before frame", "no frame", "second SOI"],
)
def test_broken_marker_structures_are_refused_as_corrupt(data: bytes) -> None:
    with pytest.raises(InvalidImage, match="corrupt"):
        jpeg_layout(data)
