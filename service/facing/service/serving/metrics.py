"""Prometheus metrics of one app: requests, stage latencies, frames, streams, the model."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import anyio
from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, Info
from prometheus_client.core import CounterMetricFamily
from prometheus_client.registry import Collector

from facing.core.onnx_sessions import CALLS_IN_FLIGHT

LATENCY_BUCKETS_S = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.075, 0.1, 0.15, 0.25, 0.5, 1.0, 2.5)


@dataclass
class Metrics:
    """A registry per app, so that apps made in one process (tests) never share counters."""

    registry: CollectorRegistry = field(default_factory=CollectorRegistry)

    def __post_init__(self) -> None:
        self.requests = Counter("facing_requests_total", "HTTP requests by route and status", ["route", "status"], registry=self.registry)
        self.stage_seconds = Histogram(
            "facing_stage_seconds", "time spent per pipeline stage", ["stage"], buckets=LATENCY_BUCKETS_S, registry=self.registry
        )
        self.frames = Counter("facing_frames_total", "frames by what became of them", ["outcome"], registry=self.registry)
        self.persons = Counter("facing_persons_total", "persons classified", registry=self.registry)
        self.internal_errors = Counter(
            "facing_internal_errors_total",
            "failures the server did not expect, by where they happened (each is logged with its traceback)",
            ["where"],
            registry=self.registry,
        )
        self.active_streams = Gauge("facing_active_streams", "WebSocket streams open now", registry=self.registry)
        # Saturation: every slot in use with requests waiting says frames queue for the cores (limits.max_concurrent_frames).
        self.frame_slots_in_use = Gauge("facing_frame_slots_in_use", "frame slots held now (decoding or analysing)", registry=self.registry)
        self.frame_slots_waiting = Gauge(
            "facing_frame_slots_waiting", "requests and streams waiting for a frame slot now", registry=self.registry
        )
        self.model = Info("facing_model", "the served model", registry=self.registry)
        self.networks = Gauge(
            "facing_network_provider", "1 for the execution provider each network runs on", ["network", "provider"], registry=self.registry
        )

        self.registry.register(NetworkCalls())

    def watch_frame_slots(self, slots: anyio.CapacityLimiter) -> None:
        """The slots' gauges read the limiter itself when scraped, so they cannot drift from it."""
        self.frame_slots_in_use.set_function(lambda: slots.borrowed_tokens)
        self.frame_slots_waiting.set_function(lambda: slots.statistics().tasks_waiting)

    def observe_frame(self, timings_ms: dict[str, float], persons: int, outcome: str | None = None) -> None:
        """A frame answered: its stage latencies, the persons in it, and for a stream's frame what became of it."""
        for stage, ms in timings_ms.items():
            self.stage_seconds.labels(stage=stage).observe(ms / 1000.0)
        self.persons.inc(persons)
        if outcome is not None:
            self.frames.labels(outcome=outcome).inc()


class NetworkCalls(Collector):
    """The process's network calls on the CPU by the threads they ran on: ``alone`` (no other call
    running: server.onnx_threads) or ``busy`` (server.onnx_busy_threads). Many busy calls say the
    frames analysed at once share the cores, and each frame takes longer than alone."""

    def collect(self) -> Iterator[CounterMetricFamily]:
        family = CounterMetricFamily(
            "facing_network_calls",
            "network calls on the CPU by the threads they ran on (alone in the process, or busy)",
            labels=["threads"],
        )
        with CALLS_IN_FLIGHT.lock:
            totals = dict(CALLS_IN_FLIGHT.totals)
        for threads, calls in totals.items():
            family.add_metric([threads], calls)
        yield family
