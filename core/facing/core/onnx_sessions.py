"""ONNX Runtime sessions for every network Facing runs: on the execution providers the settings
name, tried in order, with the CPU as the last resort.

A provider asked for must be installed (``onnxruntime-gpu`` brings CUDA and TensorRT,
``onnxruntime-openvino`` OpenVINO, each in place of the CPU build: README, Execution providers) and must take the network:
ONNX Runtime drops a provider that fails to start (CUDA without its libraries) with no more than
a log line, so each session is checked for the providers it was given. Either failure is a
``ProviderError`` that names the provider and what is installed, unless ``fallback`` is set: then
it is logged and the next provider runs the network.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import onnxruntime as ort

log = logging.getLogger("facing")

ProviderName = Literal["tensorrt", "cuda", "openvino", "cpu"]
PROVIDERS: dict[str, str] = {
    "tensorrt": "TensorrtExecutionProvider",
    "cuda": "CUDAExecutionProvider",
    "openvino": "OpenVINOExecutionProvider",
    "cpu": "CPUExecutionProvider",
}
SHORT_NAMES = {long: short for short, long in PROVIDERS.items()}


class ProviderError(ValueError):
    """An execution provider asked for that is not installed or does not run the network."""


@dataclass(frozen=True)
class OnnxOptions:
    """How every network's session is made: threads, providers in order, and what a missing one means."""

    threads: int = 1  # intra-op threads per call (0: one per core)
    providers: tuple[ProviderName, ...] = ("cpu",)
    fallback: bool = False  # a provider that is missing or fails: logged and skipped, not an error
    tensorrt_cache: Path | None = None  # TensorRT engines kept here between starts (building one takes minutes)


def requested(options: OnnxOptions) -> list[str]:
    """The providers to try, ONNX Runtime's names, in order, the CPU last whether named or not."""
    names = [PROVIDERS[p] for p in dict.fromkeys(options.providers)]
    return [p for p in names if p != PROVIDERS["cpu"]] + [PROVIDERS["cpu"]]


def provider_options(provider: str, options: OnnxOptions) -> dict[str, Any]:
    """What a provider is configured with: TensorRT caches its engines (and may fall to float16 where
    the network allows, as TensorRT chooses) where a cache folder is given."""
    if provider == PROVIDERS["tensorrt"] and options.tensorrt_cache is not None:
        return {"trt_engine_cache_enable": True, "trt_engine_cache_path": str(options.tensorrt_cache), "trt_timing_cache_enable": True}
    return {}


def installed_of(wanted: Sequence[str], available: Sequence[str], options: OnnxOptions, path: Path) -> list[str]:
    """``wanted`` less the providers this ONNX Runtime does not have: an error, or a warning with ``fallback``."""
    missing = [p for p in wanted if p not in available]
    if missing and not options.fallback:
        raise ProviderError(
            f"{path.name}: execution provider {', '.join(SHORT_NAMES[p] for p in missing)} is not installed; this ONNX Runtime"
            f" has {', '.join(SHORT_NAMES.get(p, p) for p in available)} (the gpu and openvino extras bring the others;"
            " set server.provider_fallback to run on the next one instead)"
        )
    for p in missing:
        log.warning("%s: execution provider %s is not installed; falling back", path.name, SHORT_NAMES[p])
    return [p for p in wanted if p in available]


def open_session(path: Path, options: OnnxOptions | None = None) -> ort.InferenceSession:
    """A session on ``path`` on the first provider that takes it; ValueError, with ONNX Runtime's
    reason, where the file will not load; ProviderError as the module says."""
    options = options or OnnxOptions()
    session_options = ort.SessionOptions()
    session_options.intra_op_num_threads = options.threads
    session_options.inter_op_num_threads = 1
    tried = installed_of(requested(options), ort.get_available_providers(), options, path)
    if {PROVIDERS["cuda"], PROVIDERS["tensorrt"]} & set(tried) and hasattr(ort, "preload_dlls"):
        # onnxruntime-gpu finds CUDA and cuDNN installed from pip (nvidia-* wheels) only once told to.
        ort.preload_dlls()
    try:
        session = ort.InferenceSession(
            str(path), sess_options=session_options, providers=[(p, provider_options(p, options)) for p in tried]
        )
    except Exception as exc:  # onnxruntime raises its own untyped errors for a missing or corrupt file
        raise ValueError(f"{path} is not a loadable ONNX model: {exc}") from exc
    dropped = [p for p in tried if p not in session.get_providers()]
    if dropped and not options.fallback:
        raise ProviderError(
            f"{path.name}: execution provider {', '.join(SHORT_NAMES[p] for p in dropped)} is installed but did not start"
            " (ONNX Runtime's log above says why: a missing CUDA or cuDNN library, most often)"
        )
    for p in dropped:
        log.warning("%s: execution provider %s did not start; falling back", path.name, SHORT_NAMES[p])
    return session


def runs_on(session: ort.InferenceSession) -> str:
    """The provider that runs the session's network (the first it holds), by its short name."""
    first = session.get_providers()[0]
    return SHORT_NAMES.get(first, first)
