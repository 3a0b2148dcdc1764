"""Decoding images in threads of their own, each request with a deadline: past it the request is
refused and its frame slot freed, so a frame that takes long to decode holds no slot for long."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import anyio
from starlette.requests import HTTPConnection, Request

from facing.core import errors
from facing.service.serving.http.connections import CLIENT_GONE

T = TypeVar("T")


class Decoder:
    """``workers`` threads that decode, twice the frame slots. A thread cannot be stopped, so a decode
    past its deadline runs on in its thread, holding its memory, until it ends: as many threads again
    as slots leave room for that many such decodes while the slots' own requests decode in the others;
    past that, decodes wait their turn within their own deadline. So at most 2 × the slots decodes
    exist at once, and each ends, as what is decoded is bounded before (``imaging.decode_image``:
    a 4096 × 4096 JPEG of 32 scans decodes in about 0.7 s)."""

    def __init__(self, workers: int, timeout_s: float) -> None:
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="facing-decode")
        self.timeout_s = timeout_s

    async def run(self, decode: Callable[[], T]) -> T:
        future = self.pool.submit(decode)
        try:
            with anyio.fail_after(self.timeout_s):
                return await asyncio.wrap_future(future)
        except TimeoutError:
            future.cancel()  # one still queued never starts; one running ends in its own time
            raise errors.ImageTooLarge(
                f"decoding the image took longer than {self.timeout_s:g} s (limits.decode_timeout_s); "
                "send a smaller or simpler image (a baseline JPEG or a PNG)"
            ) from None

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)


def decoder_of(connection: HTTPConnection) -> Decoder:
    """The app's decoder, for a request or a WebSocket."""
    decoder: Decoder = connection.app.state.decoder
    return decoder


async def abandon_if_gone(request: Request) -> None:
    """Ends a request whose client has closed its connection, before the work it waited for: nobody
    would read the answer, and its slot is freed for one that will. The 400 is logged and counted."""
    client_gone = request.scope.get(CLIENT_GONE)  # http/connections.py: is_disconnected() cannot see it here
    if await (request.is_disconnected() if client_gone is None else client_gone()):
        raise errors.InvalidRequest("the client closed its connection before its request was processed; abandoned")
