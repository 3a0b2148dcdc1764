"""Crafted images that cost more to decode than they weigh, built small and fast, for the tests of
the decoding bounds (unit tests and the attack battery against a real server)."""

from __future__ import annotations

import io
import struct
import zlib

from PIL import Image


def png_chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png_of_zeros(width: int, height: int, with_data: bool = True) -> bytes:
    """A real 1-bit grey PNG of black, ``width`` × ``height``, compressed row by row so that
    building a 20000 × 20000 one takes no 400 MB; without data, only its header (truncated)."""
    header = png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0))
    data = b""
    if with_data:
        packer = zlib.compressobj(9)
        row = bytes(1 + (width + 7) // 8)  # the filter byte, then the packed bits
        rows_per_chunk = max(1, (1 << 20) // len(row))
        chunk = row * rows_per_chunk
        parts = [packer.compress(chunk) for _ in range(height // rows_per_chunk)]
        parts.append(packer.compress(row * (height % rows_per_chunk)))
        parts.append(packer.flush())
        data = png_chunk(b"IDAT", b"".join(parts))
    return b"\x89PNG\r\n\x1a\n" + header + data + png_chunk(b"IEND", b"")


def jpeg(width: int, height: int, progressive: bool = False, mode: str = "L") -> bytes:
    buffer = io.BytesIO()
    Image.new(mode, (width, height), 128).save(buffer, format="JPEG", progressive=progressive)
    return buffer.getvalue()


def jpeg_with_repeated_scans(repeats: int, side: int = 4096) -> bytes:
    """A grey progressive JPEG whose last scan is spliced in ``repeats`` times: each repeat is a pass
    over every coefficient (1,000 at 4096 × 4096: 21 s to decode), for a few bytes each."""
    data = jpeg(side, side, progressive=True)
    last = data.rfind(b"\xff\xda")
    return data[:last] + data[last:-2] * repeats + data[-2:]


def jpeg_claiming(width: int, height: int) -> bytes:
    """A JPEG of 8 × 8 pixels whose frame header (SOF) says ``width`` × ``height``: a few hundred
    bytes that a decoder turns into a full-size grey frame after a second of work."""
    data = bytearray(jpeg(8, 8))
    sof = data.find(b"\xff\xc0")
    data[sof + 5 : sof + 9] = struct.pack(">HH", height, width)
    return bytes(data)
