"""``python -m facing.service``: check the settings and the model, then serve on uvicorn."""

from __future__ import annotations

import ctypes
import math
import sys

import uvicorn

from facing.core.classifier import ModelLoadError, OrientationClassifier
from facing.service.config.settings import SETTINGS_ERRORS, Settings, load_settings, settings_problem
from facing.service.foxglove.view import FoxgloveView
from facing.service.frames.networks import detectors_for
from facing.service.serving.http.app import create_app
from facing.service.serving.http.connections import http_protocol
from facing.service.serving.logs import configure_logging
from facing.service.serving.runtime import load_maps


def bound_the_heap() -> None:
    """Keep glibc from holding on to the buffers of large frames. By default it raises its mmap
    threshold after each large free, so later large buffers come from the heap and stay resident:
    twelve 4096 × 4096 frames left the server 400 MiB above idle for good. A fixed threshold sends
    buffers over 16 MiB (a 4096 × 4096 frame is 48 MiB) back to the system when freed; fixing it also
    fixes the trim threshold, set to 32 MiB so that ordinary frames reuse the heap as before
    (a 128 KiB one cost 13 % of REST latency at 640 × 480; 32 MiB costs nothing measurable)."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc: its allocator has its own policy
        return
    m_trim_threshold, m_mmap_threshold = -1, -3
    libc.mallopt(m_mmap_threshold, 16 << 20)
    libc.mallopt(m_trim_threshold, 32 << 20)


def main(argv: list[str] | None = None) -> int:
    try:
        settings: Settings = load_settings(argv)
    except SETTINGS_ERRORS as exc:  # a value refused, JSON that does not parse, a variable renamed: one line each
        print(f"facing: bad settings: {settings_problem(exc)}", file=sys.stderr)
        return 2
    configure_logging(settings.server.log_level, settings.server.log_format)
    bound_the_heap()
    try:
        # Opened here, before the port is bound, so a broken model fails the start loudly.
        classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
        detectors = detectors_for(settings)
        maps = load_maps(settings)
        foxglove = FoxgloveView.configured(settings.foxglove)  # its port taken before the server's, its failure as clear
    except (ModelLoadError, ValueError, OSError) as exc:  # MapError is a ValueError
        print(f"facing: {exc}", file=sys.stderr)
        return 2
    uvicorn.run(
        create_app(settings, classifier, detectors, maps, foxglove),
        host=settings.server.host,
        port=settings.server.port,
        log_level=settings.server.log_level,
        log_config=None,  # keep our handlers: uvicorn's loggers then write through them
        access_log=False,  # the app logs each request itself, with its timings
        ws_per_message_deflate=False,  # per-message compression off: frames are JPEG or PNG already
        ws_max_size=settings.limits.max_request_bytes,  # a bigger message closes the stream with 1009
        # No limit_concurrency: it counts open sockets, so idle ones made every route answer 503. The app
        # counts requests instead (http/connections.py, limits.max_connections), and sockets are closed
        # when their headers are late or they idle between requests.
        http=http_protocol(settings.limits.header_timeout_s),
        timeout_keep_alive=math.ceil(settings.limits.keep_alive_timeout_s),  # uvicorn takes whole seconds
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
