"""A tiny YOLO-format ONNX model, built here so the YOLO detector is tested on a real ONNX Runtime session.

Its candidates are fixed, and every score is scaled by the frame's mean brightness in [0, 1]:
a black frame has no detections, so the test sees that the letterboxed image reaches the model.
"""

from __future__ import annotations

from pathlib import Path

import onnx
import torch
from torch import nn

CLASSES = 80


class TinyYolo(nn.Module):
    def __init__(self, candidates: list[tuple[float, float, float, float, int, float]], end_to_end: bool = False) -> None:
        """``candidates``: (cx, cy, w, h, class, score) in the model's 640×640 input pixels."""
        super().__init__()
        self.end_to_end = end_to_end
        boxes = torch.tensor([c[:4] for c in candidates], dtype=torch.float32).T  # 4 × N
        scores = torch.zeros(CLASSES, len(candidates))
        for j, c in enumerate(candidates):
            scores[int(c[4]), j] = c[5]
        self.register_buffer("boxes", boxes)
        self.register_buffer("scores", scores)
        self.register_buffer("classes", torch.tensor([float(c[4]) for c in candidates]))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        n = images.shape[0]
        brightness = images.mean(dim=(1, 2, 3))  # n
        if self.end_to_end:
            cx, cy, w, h = self.boxes
            corners = torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])[None].expand(n, -1, -1)
            score = self.scores.max(dim=0).values[None] * brightness[:, None]
            classes = self.classes[None].expand(n, -1)
            return torch.cat([corners, score[:, None], classes[:, None]], dim=1).transpose(1, 2)  # n × N × 6
        return torch.cat([self.boxes[None].expand(n, -1, -1), self.scores[None] * brightness[:, None, None]], dim=1)  # n × 84 × N


def build_tiny_yolo(
    path: Path,
    candidates: list[tuple[float, float, float, float, int, float]],
    end_to_end: bool = False,
    names: dict[int, str] | None = None,
) -> Path:
    torch.onnx.export(
        TinyYolo(candidates, end_to_end).eval(),
        (torch.zeros(1, 3, 640, 640),),
        str(path),
        input_names=["images"],
        output_names=["output0"],
        dynamo=False,
    )
    model = onnx.load(str(path))
    # What Ultralytics writes into its exports' metadata.
    meta = {"imgsz": "[640, 640]", "stride": "32", "task": "detect", "names": str(names or {0: "person", 1: "bicycle", 2: "car"})}
    for key, value in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(path))
    return path
