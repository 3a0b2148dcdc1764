"""What the server holds, built once from the settings: the networks (``frames.networks``), the
stored maps, the slots that bound how many frames are analysed at once, the Foxglove view, and
whether it is ready.

No HTTP here: the HTTP layer (``serving/http/``) holds one ``Runtime`` and hands it to its routes.
"""

from __future__ import annotations

from dataclasses import dataclass

import anyio

from facing.core.classifier import OrientationClassifier
from facing.service.config.settings import Settings
from facing.service.foxglove.view import FoxgloveView
from facing.service.frames.networks import Networks
from facing.service.frames.stream import StreamFrames
from facing.service.perception.detectors.base import Detector
from facing.service.planning.maps import MapStore


@dataclass
class Runtime:
    settings: Settings
    networks: Networks
    maps: MapStore
    # Frames decoded and analysed at once, REST and streams together: each holds a decoded image and
    # the detector's scratch, so this is what bounds the server's memory (docs, "Limits").
    frame_slots: anyio.CapacityLimiter
    foxglove: FoxgloveView | None = None  # the live Foxglove view and its recording, where the settings ask for them
    ready: bool = False
    active_streams: int = 0

    def stream_frames(self) -> StreamFrames:
        """A new stream's frames, as the settings configure one: their budget, camera and the stored maps."""
        return StreamFrames(self.networks, self.settings.stream.budget_ms, self.settings.planner.camera, self.maps)

    def close(self) -> None:
        """What must be finished on the way out: the Foxglove server and its recording."""
        if self.foxglove is not None:
            self.foxglove.close()
            self.foxglove = None


def load_maps(settings: Settings) -> MapStore:
    """The map store, with the maps of ``planner.maps_dir``; a bad map file raises MapError."""
    planner = settings.planner
    return MapStore.loaded(planner.max_maps, planner.max_map_cells, planner.maps_dir, planner.max_stored_cells)


def build_runtime(
    settings: Settings,
    classifier: OrientationClassifier | None = None,
    detectors: dict[str, Detector] | None = None,
    maps: MapStore | None = None,
    foxglove: FoxgloveView | None = None,
) -> Runtime:
    """The runtime, opening the ONNX sessions, loading the maps and starting the Foxglove view that are not given."""
    return Runtime(
        settings=settings,
        networks=Networks.load(settings, classifier, detectors),
        maps=maps or load_maps(settings),
        frame_slots=anyio.CapacityLimiter(settings.limits.max_concurrent_frames),
        # Last: a port or a file is taken only once everything before it has loaded.
        foxglove=foxglove or FoxgloveView.configured(settings.foxglove),
    )
