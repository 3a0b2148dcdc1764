"""Decoding uploaded images safely: known formats only, bounded pixels, truncation caught."""

from __future__ import annotations

import io
import warnings

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from facing.core.errors import EmptyBody, ImageTooLarge, InvalidImage, UnsupportedMediaType

JPEG_MAGIC = b"\xff\xd8\xff"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
IMAGE_TYPES = {"image/jpeg": "JPEG", "image/jpg": "JPEG", "image/png": "PNG"}


def sniff_format(data: bytes) -> str:
    """'JPEG' or 'PNG' from the first bytes; anything else is refused."""
    if not data:
        raise EmptyBody("the request carries no image bytes")
    if data.startswith(JPEG_MAGIC):
        return "JPEG"
    if data.startswith(PNG_MAGIC):
        return "PNG"
    raise UnsupportedMediaType("the body is neither a JPEG nor a PNG image")


def decode_image(data: bytes, max_pixels: int) -> NDArray[np.uint8]:
    """An H × W × 3 RGB uint8 array. The size is read from the header and checked before
    any pixel is decoded, so a small file that claims a huge image costs nothing."""
    fmt = sniff_format(data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            image = Image.open(io.BytesIO(data), formats=[fmt])
            width, height = image.size
            if width <= 0 or height <= 0:
                raise InvalidImage(f"the {fmt} image has no pixels ({width}×{height})")
            if width * height > max_pixels:
                raise ImageTooLarge(f"the image is {width}×{height} = {width * height} pixels; the limit is {max_pixels}")
            image.load()
            # An RGB image is used as it is: a converted copy of a 4096 × 4096 frame is 48 MB more at the peak.
            rgb = image if image.mode == "RGB" else image.convert("RGB")
    except (ImageTooLarge, InvalidImage):
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise ImageTooLarge(f"the image is too large to decode: {exc}") from exc
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InvalidImage(f"the {fmt} image cannot be decoded ({exc}); is it truncated or corrupt?") from exc
    return np.asarray(rgb, dtype=np.uint8)
