"""ONNX Runtime sessions for every network Facing runs: on the execution providers the settings
name, tried in order, with the CPU as the last resort.

A provider asked for must be installed (``onnxruntime-gpu`` brings CUDA and TensorRT,
``onnxruntime-openvino`` OpenVINO, each in place of the CPU build: docs/providers.md) and must take the network:
ONNX Runtime drops a provider that fails to start (CUDA without its libraries) with no more than
a log line, so each session is checked for the providers it was given. Either failure is a
``ProviderError`` that names the provider and what is installed, unless ``fallback`` is set: then
it is logged and the next provider runs the network.
"""

from __future__ import annotations

import logging
import math
import os
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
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

    # A call alone in the process gets every core; one while another runs gets one, so that frames
    # analysed at once keep a core each (bench/facing/bench/threads.py measured the choice).
    threads: int = 0  # intra-op threads per call (0: one per core this process may use)
    busy_threads: int = 1  # the same while another network call runs in the process (0: as many as threads)
    providers: tuple[ProviderName, ...] = ("cpu",)
    fallback: bool = False  # a provider that is missing or fails: logged and skipped, not an error
    tensorrt_cache: Path | None = None  # TensorRT engines kept here between starts (building one takes minutes)


CGROUP_CPU_MAX = Path("/sys/fs/cgroup/cpu.max")


def usable_cores(cpu_max: Path = CGROUP_CPU_MAX) -> int:
    """The cores this process may run on: its CPU affinity, and a container's CPU quota (cgroup v2
    ``cpu.max``, e.g. ``docker run --cpus 2``) where one is set. ONNX Runtime's own default counts
    the machine's cores and knows no quota: in a container held to two CPUs of 64 it would start a
    thread for each of the 64."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    try:
        quota, period = cpu_max.read_text().split()[:2]
    except (OSError, ValueError):
        return cores
    if quota == "max":
        return cores
    return max(1, min(cores, math.ceil(int(quota) / int(period))))


def intra_op_threads(options: OnnxOptions) -> int:
    """The intra-op threads a call gets while it is the process's only network call: as set, or one per usable core for 0."""
    return options.threads if options.threads > 0 else usable_cores()


def busy_intra_op_threads(options: OnnxOptions) -> int:
    """The intra-op threads a call gets while another network call runs: as set, or as many as alone for 0."""
    return options.busy_threads if options.busy_threads > 0 else intra_op_threads(options)


class CallsInFlight:
    """How many network calls of this process are running now, across every session."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.count = 0
        self.totals = {"alone": 0, "busy": 0}  # the process's calls on a ThreadedSession, as they ran (/metrics)

    def enter(self, tally: dict[str, int] | None = None) -> bool:
        """Counts a call in, and in ``tally`` and the totals as alone or busy; whether it is alone."""
        with self.lock:
            self.count += 1
            alone = self.count == 1
            how = "alone" if alone else "busy"
            self.totals[how] += 1
            if tally is not None:
                tally[how] += 1
            return alone

    def leave(self) -> None:
        with self.lock:
            self.count -= 1

    @contextmanager
    def held(self) -> Iterator[None]:
        """Counted in for the block: the calls in it run as beside another (to warm those sessions up)."""
        self.enter()
        try:
            yield
        finally:
            self.leave()


CALLS_IN_FLIGHT = CallsInFlight()


class ThreadedSession(ort.InferenceSession):  # type: ignore[misc]  # onnxruntime has no type hints
    """A network on the CPU with two sessions: a call alone in the process runs on the many threads
    of this one, a call while another runs on the few of ``busy``. Every thread a call gets speeds up
    one robot's frames, but frames analysed at once would each take them from the others: four
    clients at once got 0.74× the answers a second of one thread a call (bench/facing/bench/threads.py)."""

    def __init__(self, path: str, alone: ort.SessionOptions, busy: ort.SessionOptions, providers: list[Any]) -> None:
        super().__init__(path, sess_options=alone, providers=providers)
        self.busy = ort.InferenceSession(path, sess_options=busy, providers=providers)
        self.calls = {"alone": 0, "busy": 0}  # how the calls ran, for the tests and the benchmarks

    def run(self, output_names: Any, input_feed: Any, run_options: Any = None) -> Any:
        alone = CALLS_IN_FLIGHT.enter(self.calls)
        try:
            if alone:
                return super().run(output_names, input_feed, run_options)
            return self.busy.run(output_names, input_feed, run_options)
        finally:
            CALLS_IN_FLIGHT.leave()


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
            f" has {', '.join(SHORT_NAMES.get(p, p) for p in available)} (ONNX Runtime's GPU and OpenVINO builds bring"
            " the others: docs/providers.md; set server.provider_fallback to run on the next one instead)"
        )
    for p in missing:
        log.warning("%s: execution provider %s is not installed; falling back", path.name, SHORT_NAMES[p])
    return [p for p in wanted if p in available]


def session_options(threads: int) -> ort.SessionOptions:
    """A session's options with ``threads`` intra-op threads."""
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    # Each session has its own pool, whose workers spin for a while after a call: the route calls
    # three networks in turn, so on two cores the workers of the last one spun against the next
    # one's (two threads a call took 134 ms a route against 77 on one). Stopped when a call
    # returns, two threads took 47 ms (bench/facing/bench/threads.py).
    options.add_session_config_entry("session.force_spinning_stop", "1")
    return options


def open_session(path: Path, options: OnnxOptions | None = None) -> ort.InferenceSession:
    """A session on ``path`` on the first provider that takes it; ValueError, with ONNX Runtime's
    reason, where the file will not load; ProviderError as the module says."""
    options = options or OnnxOptions()
    tried = installed_of(requested(options), ort.get_available_providers(), options, path)
    if {PROVIDERS["cuda"], PROVIDERS["tensorrt"]} & set(tried) and hasattr(ort, "preload_dlls"):
        # onnxruntime-gpu finds CUDA and cuDNN installed from pip (nvidia-* wheels) only once told to.
        ort.preload_dlls()
    providers = [(p, provider_options(p, options)) for p in tried]
    alone, busy = intra_op_threads(options), busy_intra_op_threads(options)
    try:
        if tried == [PROVIDERS["cpu"]] and busy != alone:  # threads are the CPU provider's alone
            session: ort.InferenceSession = ThreadedSession(str(path), session_options(alone), session_options(busy), providers)
        else:
            session = ort.InferenceSession(str(path), sess_options=session_options(alone), providers=providers)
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
