"""Where each person's label goes on a picture, so that neighbours' labels never print over each other.

One layout for every picture Facing draws: the client's overlays (``draw.py``), the server's
Foxglove view (``facing.service.foxglove.scene``) and the live page (``placeLabels`` in the
service's ``static/page.js``, which a browser test keeps equal to this one). Plain Python, no
dependencies, so that the client's own package carries it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class LabelBox:
    x: float
    y: float  # the text's baseline
    width: float
    height: float

    def overlaps(self, other: LabelBox) -> bool:
        return (
            self.x < other.x + other.width
            and other.x < self.x + self.width
            and self.y - self.height < other.y
            and other.y - other.height < self.y
        )


def place_labels(boxes: Sequence[Sequence[float]], widths: Sequence[float], image_height: float, line: float) -> list[LabelBox]:
    """Where each person's label goes (``boxes`` ``[x, y, w, h]``, each label ``widths[i]`` wide and
    ``line`` high): above its box where that is free, else the nearest free row above or below it.
    Taller people (nearer the camera) are placed first and keep the place above their box."""
    order = sorted(range(len(boxes)), key=lambda i: -boxes[i][3])
    placed: dict[int, LabelBox] = {}
    for i in order:
        x, y = float(boxes[i][0]), float(boxes[i][1])
        home = max(line, y - 4)
        # Rows in turn away from the box's top, above first, then below. A label placed before blocks
        # at most two of these rows (they need not line up), so 2n each way always hold a free one.
        for step in range(4 * len(boxes) + 1):
            shift = (step + 1) // 2 * (-1 if step % 2 else 1)
            baseline = home + shift * line
            if baseline < line or baseline > max(image_height, line):
                continue
            candidate = LabelBox(x, baseline, widths[i], line)
            if not any(candidate.overlaps(other) for other in placed.values()):
                placed[i] = candidate
                break
        else:
            placed[i] = LabelBox(x, home, widths[i], line)  # no free row in reach: overlap rather than vanish
    return [placed[i] for i in range(len(boxes))]
