"""Decoding uploaded images safely: known formats only, the cost of decoding bounded from the header
(pixels, longest side, a JPEG's scans and the data its size needs) before any pixel is decoded."""

from __future__ import annotations

import io
import re
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from facing.core.errors import EmptyBody, ImageTooLarge, InvalidImage, UnsupportedMediaType

JPEG_MAGIC = b"\xff\xd8\xff"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
IMAGE_TYPES = {"image/jpeg": "JPEG", "image/jpg": "JPEG", "image/png": "PNG"}
# The settings' defaults, for callers that do not pass their own: one source for both.
MAX_SIDE = 8192  # limits.max_side's default: longest side, pixels
MAX_JPEG_SCANS = 32  # limits.max_jpeg_scans's default: a camera's progressive JPEG has about 10
# SOF0 … SOF15 but DHT (C4), JPG (C8) and DAC (CC), which share the range; SOF9 and up are arithmetic-coded.
JPEG_FRAME_MARKERS = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
JPEG_STANDALONE_MARKERS = frozenset({0x01, *range(0xD0, 0xD8)})  # TEM and RST0–7: no length follows
# A scan's coded data ends at the first marker other than a restart: 0xFF followed by anything but
# 0x00 (a stuffed 0xFF in the data), RST0–7 or another 0xFF (a fill byte before the marker). Searched
# in C, as the walk holds the GIL: 36 ms for a 9 MB 4096 × 4096 frame of noise, where a loop in Python
# over each 0xFF took 65 ms (timed on cv2.imencode of such a frame at quality 90, 10 runs).
JPEG_SCAN_END = re.compile(rb"\xff[\x01-\xcf\xd8-\xfe]")


def sniff_format(data: bytes) -> str:
    """'JPEG' or 'PNG' from the first bytes; anything else is refused."""
    if not data:
        raise EmptyBody("the request carries no image bytes")
    if data.startswith(JPEG_MAGIC):
        return "JPEG"
    if data.startswith(PNG_MAGIC):
        return "PNG"
    raise UnsupportedMediaType("the body is neither a JPEG nor a PNG image")


@dataclass(frozen=True)
class JpegLayout:
    """What a JPEG's markers say, read without decoding: its size, its scans, the bytes of coded data."""

    width: int
    height: int
    scans: int
    coded_bytes: int
    arithmetic: bool


def jpeg_layout(data: bytes) -> JpegLayout:
    """Walks a JPEG's markers (SOI, segments with their lengths, each scan's coded data up to the next
    marker that is not a restart) to EOI or the end of the data, decoding nothing."""
    size = len(data)
    pos, scans, coded = 2, 0, 0
    frame: tuple[int, int, bool] | None = None
    while pos < size:
        if data[pos] != 0xFF:
            raise InvalidImage(f"the JPEG has no marker where one must be (byte {pos}); is it corrupt?")
        while pos < size and data[pos] == 0xFF:  # fill bytes may precede a marker
            pos += 1
        if pos >= size:
            break
        marker = data[pos]
        pos += 1
        if marker == 0xD9:  # EOI: whatever follows is not the image
            break
        if marker in JPEG_STANDALONE_MARKERS:
            continue
        if marker == 0xD8:
            raise InvalidImage("the JPEG starts a second image inside the first (SOI again); is it corrupt?")
        if pos + 2 > size:
            break
        length = int.from_bytes(data[pos : pos + 2], "big")
        if length < 2:
            raise InvalidImage(f"the JPEG has a segment of length {length} (byte {pos}); is it corrupt?")
        if marker in JPEG_FRAME_MARKERS:
            if frame is not None:
                raise InvalidImage("the JPEG has two frame headers (SOF); is it corrupt?")
            if pos + 7 > size:
                break
            height = int.from_bytes(data[pos + 3 : pos + 5], "big")
            width = int.from_bytes(data[pos + 5 : pos + 7], "big")
            frame = (width, height, marker >= 0xC9)
        pos += length
        if marker == 0xDA:
            if frame is None:
                raise InvalidImage("the JPEG has a scan before its frame header (SOS before SOF); is it corrupt?")
            scans += 1
            start = pos
            end = JPEG_SCAN_END.search(data, pos)
            pos = size if end is None else end.start()
            coded += max(pos - start, 0)
    if frame is None:
        raise InvalidImage("the JPEG has no frame header (SOF), so no size; is it truncated or corrupt?")
    if scans == 0:
        raise InvalidImage("the JPEG has no image data (no scan); is it truncated or corrupt?")
    return JpegLayout(frame[0], frame[1], scans, coded, frame[2])


def check_jpeg(data: bytes, width: int, height: int, max_jpeg_scans: int) -> None:
    """Refuses, before decoding, a JPEG whose decoding costs more than its size says: each scan is a
    pass over every coefficient (1,000 scans of 4096 × 4096: 21 s), so more than a camera writes are
    refused; and Huffman coding spends at least one bit on each 8 × 8 block's DC coefficient of the
    full-resolution component, so data shorter than that is not the image its header claims (a
    631-byte "4096 × 4096" took a second of work to decode into grey)."""
    layout = jpeg_layout(data)
    if layout.scans > max_jpeg_scans:
        raise ImageTooLarge(
            f"the JPEG has {layout.scans} scans; at most {max_jpeg_scans} are decoded (limits.max_jpeg_scans; "
            "a camera's progressive JPEG has about 10)"
        )
    blocks = -(-width // 8) * -(-height // 8)
    if not layout.arithmetic and layout.coded_bytes * 8 < blocks:
        raise InvalidImage(
            f"the JPEG says it is {width}×{height}, which takes at least {-(-blocks // 8)} bytes of coded data; "
            f"it holds {layout.coded_bytes}: it is truncated or corrupt"
        )


def check_size(fmt: str, width: int, height: int, max_pixels: int, max_side: int) -> None:
    """The size from the header against what decoding it would cost: width × height × 3 bytes of RGB,
    and the longest side (a 1 × 16,777,216 PNG is within the pixels but cost 430 MB to handle)."""
    if width <= 0 or height <= 0:
        raise InvalidImage(f"the {fmt} image has no pixels ({width}×{height})")
    if width * height > max_pixels:
        raise ImageTooLarge(
            f"the image is {width}×{height} = {width * height} pixels ({width * height * 3} bytes decoded); "
            f"the limit is {max_pixels} pixels (limits.max_pixels)"
        )
    if max(width, height) > max_side:
        raise ImageTooLarge(f"the image is {width}×{height}; its longest side may be at most {max_side} pixels (limits.max_side)")


def open_checked(data: bytes, max_pixels: int, max_side: int, max_jpeg_scans: int) -> Image.Image:
    """The image opened with its header read and every check passed; no pixel decoded yet."""
    fmt = sniff_format(data)
    with warnings.catch_warnings():
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        image = Image.open(io.BytesIO(data), formats=[fmt])
    width, height = image.size
    check_size(fmt, width, height, max_pixels, max_side)
    if fmt == "JPEG":
        check_jpeg(data, width, height, max_jpeg_scans)
    return image


def refusal(fmt: str, exc: Exception) -> ImageTooLarge | InvalidImage:
    """Pillow's own refusals as ours."""
    if isinstance(exc, Image.DecompressionBombError | Image.DecompressionBombWarning):
        return ImageTooLarge(f"the image is too large to decode: {exc}")
    return InvalidImage(f"the {fmt} image cannot be decoded ({exc}); is it truncated or corrupt?")


PILLOW_ERRORS = (Image.DecompressionBombError, Image.DecompressionBombWarning, UnidentifiedImageError, OSError, SyntaxError, ValueError)


def image_size(data: bytes, max_pixels: int, max_side: int = MAX_SIDE, max_jpeg_scans: int = MAX_JPEG_SCANS) -> tuple[int, int]:
    """(width, height) from the header, with every check of ``decode_image`` done; nothing decoded."""
    fmt = sniff_format(data)
    try:
        with open_checked(data, max_pixels, max_side, max_jpeg_scans) as image:
            return image.size
    except PILLOW_ERRORS as exc:
        raise refusal(fmt, exc) from exc


def decode_image(data: bytes, max_pixels: int, max_side: int = MAX_SIDE, max_jpeg_scans: int = MAX_JPEG_SCANS) -> NDArray[np.uint8]:
    """An H × W × 3 RGB uint8 array. The size (and for a JPEG its markers) is read from the header
    and checked before any pixel is decoded, so a small file that claims a huge image costs nothing."""
    fmt = sniff_format(data)
    try:
        image = open_checked(data, max_pixels, max_side, max_jpeg_scans)
        image.load()
        # An RGB image is used as it is: a converted copy of a 4096 × 4096 frame is 48 MB more at the peak.
        rgb = image if image.mode == "RGB" else image.convert("RGB")
    except PILLOW_ERRORS as exc:
        raise refusal(fmt, exc) from exc
    return np.asarray(rgb, dtype=np.uint8)
