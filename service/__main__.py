"""``python -m service``: check the settings and the model, then serve on uvicorn."""

from __future__ import annotations

import ctypes
import sys

import uvicorn
from pydantic import ValidationError

from service.app import build_detectors, build_map_store, create_app
from service.classifier import OrientationClassifier
from service.errors import ModelLoadError
from service.logs import configure_logging
from service.settings import Settings, load_settings


def bound_the_heap() -> None:
    """Keep glibc from holding on to freed frames. By default it raises its mmap threshold after each
    large free (so later frames come from the heap and stay resident) and gives every worker thread an
    arena of its own: twelve 4096 × 4096 frames left the server 400 MiB above idle for good."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc: its allocator has its own policy
        return
    m_mmap_threshold, m_arena_max = -3, -8
    libc.mallopt(m_mmap_threshold, 1 << 20)  # a fixed threshold: buffers over 1 MiB go back to the system when freed
    libc.mallopt(m_arena_max, 2)


def main(argv: list[str] | None = None) -> int:
    try:
        settings: Settings = load_settings(argv)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
        print(f"facing: bad settings: {problems}", file=sys.stderr)
        return 2
    configure_logging(settings.log_level, settings.log_format)
    bound_the_heap()
    try:
        # Opened here, before the port is bound, so a broken model fails the start loudly.
        classifier = OrientationClassifier.load(settings.model_path, settings.onnx_threads)
        detectors = build_detectors(settings)
        maps = build_map_store(settings)
    except (ModelLoadError, ValueError, OSError) as exc:  # MapError is a ValueError
        print(f"facing: {exc}", file=sys.stderr)
        return 2
    uvicorn.run(
        create_app(settings, classifier, detectors, maps),
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level,
        log_config=None,  # keep our handlers: uvicorn's loggers then write through them
        access_log=False,  # the app logs each request itself, with its timings
        ws_per_message_deflate=False,  # per-message compression off: frames are JPEG or PNG already
        ws_max_size=settings.max_request_bytes,  # a bigger message closes the stream with 1009
        limit_concurrency=settings.max_connections,  # past it uvicorn answers 503: bodies held at once are bounded
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
