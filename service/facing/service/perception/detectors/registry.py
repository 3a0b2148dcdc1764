"""The person detectors the service offers, one line each, and what is made from that list: the
``detectors`` settings group (``detectors.default`` and a group per detector), the names
requests and streams may ask for, the docs' table, and the detectors themselves.

Adding a detector is one module that defines it, its settings model and its ``DETECTOR =
DetectorSpec(...)``, and one line in ``DETECTORS`` below (``tests/service/perception/test_registry.py``
registers a fake one that way).
"""

from __future__ import annotations

from collections.abc import Collection
from typing import TYPE_CHECKING, Any, ClassVar

from pydantic import BaseModel, Field, create_model, model_validator

from facing.core.onnx_sessions import OnnxOptions
from facing.service.perception.detectors import centernet, haar, hog, movenet, yolo
from facing.service.perception.detectors.base import Detector, DetectorSettingsT, DetectorSpec, Shared, WithinSide

DETECTORS: tuple[DetectorSpec[Any], ...] = (hog.DETECTOR, haar.DETECTOR, movenet.DETECTOR, centernet.DETECTOR, yolo.DETECTOR)
DETECTOR_NAMES: tuple[str, ...] = tuple(spec.name for spec in DETECTORS)


class DetectorChoice(BaseModel):
    """The person detectors: which one runs when a request gives no boxes, what they share, and a
    group of each one's own settings, by its name.

    ``detector_settings`` makes the model with the groups, one per detector of the registry."""

    specs: ClassVar[tuple[DetectorSpec[Any], ...]] = ()

    # CenterNet finds the large, close, sitting and crowded people of a robot's view (169 of the
    # eye-level dev set's first 179 at IoU 0.3, MoveNet at 384 px 158, HOG 27) with precision 0.94
    # on PETS; HOG, the paper's detector, is --preset paper.
    default: str = Field("centernet", description="the person detector used when a request gives no boxes (a stream may pick another)")
    nms_iou: float = Field(0.4, gt=0.0, le=1.0, description="non-maximum suppression overlap for every detector's boxes")

    @model_validator(mode="after")
    def _default_can_be_built(self) -> DetectorChoice:
        specs = {spec.name: spec for spec in self.specs}
        if self.default not in specs:
            raise ValueError(f"detectors.default must be one of {', '.join(specs)}, not {self.default!r}")
        why = specs[self.default].unavailable(self.own(specs[self.default]))
        if why is not None:
            raise ValueError(f"detectors.default is {self.default!r}, but {why}")
        return self

    def own(self, spec: DetectorSpec[DetectorSettingsT]) -> DetectorSettingsT:
        """The settings group of the detector ``spec`` describes, typed as its own."""
        group = getattr(self, spec.name)
        assert isinstance(group, spec.settings), f"detectors.{spec.name} is not a {spec.settings.__name__}"
        return group


def detector_settings(specs: tuple[DetectorSpec[Any], ...]) -> type[DetectorChoice]:
    """The ``detectors`` settings group for these detectors: ``DetectorChoice`` and one field each."""
    groups: dict[str, Any] = {spec.name: (spec.settings, Field(default_factory=spec.settings, description=spec.summary)) for spec in specs}
    model = create_model("DetectorSettings", __base__=DetectorChoice, __doc__=DetectorChoice.__doc__, **groups)
    model.specs = specs
    return model


if TYPE_CHECKING:
    DetectorSettings = DetectorChoice
else:
    DetectorSettings = detector_settings(DETECTORS)


def build_detectors(
    settings: DetectorChoice, onnx: OnnxOptions, max_side: int, names: Collection[str] | None = None
) -> dict[str, Detector]:
    """Every detector these settings can build, by name (streams may switch between them), or those
    of ``names`` alone (a session each network opens is not made for nothing), each seeing frames no
    longer than ``max_side`` pixels (``WithinSide``)."""
    shared = Shared(nms_iou=settings.nms_iou, onnx=onnx)
    built: dict[str, Detector] = {}
    for spec in settings.specs:
        if names is not None and spec.name not in names:
            continue
        own = settings.own(spec)
        if spec.unavailable(own) is None:
            built[spec.name] = WithinSide(spec.build(own, shared), max_side, spec.name)
    return built


def detectors_table(specs: tuple[DetectorSpec[Any], ...] = DETECTORS) -> str:
    """The docs' table of detectors, in Markdown."""
    rows = ["| detector | what it is | its settings |", "| --- | --- | --- |"]
    for spec in specs:
        fields = ", ".join(f"`detectors.{spec.name}.{field}`" for field in spec.settings.model_fields)
        rows.append(f"| `{spec.name}` | {spec.summary} | {fields or 'none'} |")
    return "\n".join(rows)
