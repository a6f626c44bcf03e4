"""Where each robot's label goes on the overlay when robots crowd: labels that do not overlap. Pure.

Each robot has a label box (its id, symbols and last log line, stacked) that goes beside its LED.
Labels are placed one by one, in priority order (a robot with more to show first, then by id): at
the first of right of the LED, left of it, above right and below right where the box overlaps no
label placed before, inside the frame if one such is (a robot at the frame's edge keeps its
label, half out); a label with no such place is hidden (its ring is still drawn) and counted.
The greedy order keeps the result deterministic and costs a few box tests per robot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

GAP = 15.0  # px between the LED and its label


@dataclass(frozen=True)
class Label:
    key: str
    u: float  # the LED (px)
    v: float
    width: float  # the label box (px)
    height: float
    priority: float = 0.0  # higher first


Box = tuple[float, float, float, float]  # left, top, right, bottom


def _candidates(lab: Label) -> list[Box]:
    w, h, u, v = lab.width, lab.height, lab.u, lab.v
    top = v - 10.0 - 12.0  # the id's baseline sits 10 px above the LED: its text rises ~12 px above it
    return [(u + GAP, top, u + GAP + w, top + h), (u - GAP - w, top, u - GAP, top + h),
            (u + GAP, v - 20.0 - h, u + GAP + w, v - 20.0), (u + GAP, v + 14.0, u + GAP + w, v + 14.0 + h)]


def _overlaps(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def place_labels(labels: Sequence[Label], width: float, height: float) -> dict[str, Box | None]:
    """Each label's box (left, top, right, bottom in px), or None where it is hidden."""
    placed: list[Box] = []
    out: dict[str, Box | None] = {}
    for lab in sorted(labels, key=lambda lb: (-lb.priority, lb.key)):
        free = [box for box in _candidates(lab) if not any(_overlaps(box, p) for p in placed)]
        inside = [b for b in free if b[0] >= 0 and b[1] >= 0 and b[2] <= width and b[3] <= height]
        ranked = inside or free
        chosen = ranked[0] if ranked else None
        if chosen is not None:
            placed.append(chosen)
        out[lab.key] = chosen
    return out
