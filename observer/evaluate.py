"""Identification quality of observer output against ground truth (simulated clips): pure bookkeeping.

Input: per frame, the lines the observer wrote ({"id", "u", "v", "x", "y"}, as `swarm observe` writes them) and
the true robots (id, u, v, x, y, visible), plus the distractors' pixels. A line is *right* when
its robot's true LED is within ``radius_px`` of it in that frame, *wrong* otherwise.

- frames to identification: from a robot's first visible frame to its first right line;
- recall after identification: of the frames from then on in which the robot is visible, the
  share with a right line for it (or, with ``recall_from``, of every visible frame from that one on);
- wrong-id rate: wrong lines over all lines;
- lines at distractors: lines within ``radius_px`` of a distractor light (and not right), the
  distractors fixed or given per frame (a moving glare);
- world error: distance between a right line's (x, y) and the truth, metres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt


class TruthLike(Protocol):
    @property
    def id(self) -> str: ...
    @property
    def u(self) -> float: ...
    @property
    def v(self) -> float: ...
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def visible(self) -> bool: ...


@dataclass(frozen=True)
class Quality:
    robots: int
    identified: int  # robots with at least one right line
    frames_to_id: dict[str, int | None]  # None: never identified
    recall: float  # right robot-frames / visible robot-frames after identification
    visible_after_id: int
    missed_after_id: int
    lines: int
    wrong: int
    at_distractors: int
    world_err_median_m: float
    world_err_p95_m: float

    @property
    def wrong_rate(self) -> float:
        return self.wrong / self.lines if self.lines else 0.0

    @property
    def max_frames_to_id(self) -> int | None:
        values = list(self.frames_to_id.values())
        if not values or any(v is None for v in values):
            return None
        return max(v for v in values if v is not None)

    def as_dict(self) -> dict[str, Any]:
        return {
            "robots": self.robots, "identified": self.identified, "max_frames_to_id": self.max_frames_to_id,
            "recall": self.recall, "visible_after_id": self.visible_after_id, "missed_after_id": self.missed_after_id,
            "lines": self.lines, "wrong": self.wrong, "wrong_rate": self.wrong_rate,
            "at_distractors": self.at_distractors, "world_err_median_m": self.world_err_median_m,
            "world_err_p95_m": self.world_err_p95_m,
        }


def evaluate(lines: Sequence[Sequence[Mapping[str, Any]]], truth: Sequence[Sequence[TruthLike]],
             distractor_px: npt.ArrayLike | Sequence[npt.ArrayLike] = (), *, radius_px: float = 6.0,
             recall_from: int | None = None) -> Quality:
    """Quality of ``lines[f]`` (the lines of frame f) against ``truth[f]`` (see the module docstring).

    ``distractor_px``: the distractors' pixels (D, 2) for the whole clip, or one such array per
    frame (moving ones). ``recall_from``: count recall over every visible robot-frame from this
    frame on (the independent data's rule) instead of from each robot's identification on.
    """
    if len(lines) != len(truth):
        raise ValueError(f"{len(lines)} frames of lines but {len(truth)} frames of truth")
    per_frame = isinstance(distractor_px, list) and len(distractor_px) == len(truth) and len(truth) > 0 and \
        np.asarray(distractor_px[0], dtype=np.float64).ndim == 2
    fixed = None if per_frame else np.asarray(distractor_px, dtype=np.float64).reshape(-1, 2)
    ids = [r.id for r in truth[0]] if truth else []
    first_visible: dict[str, int] = {}
    first_right: dict[str, int] = {}
    right_frames: dict[str, set[int]] = {i: set() for i in ids}
    n_lines = wrong = at_dist = 0
    errors: list[float] = []
    for f, (frame_lines, frame_truth) in enumerate(zip(lines, truth)):
        by_id = {r.id: r for r in frame_truth}
        for r in frame_truth:
            if r.visible and r.id not in first_visible:
                first_visible[r.id] = f
        dpx = np.asarray(distractor_px[f], dtype=np.float64).reshape(-1, 2) if fixed is None else fixed  # type: ignore[index]
        for line in frame_lines:
            n_lines += 1
            true = by_id.get(str(line["id"]))
            if true is not None and math.hypot(line["u"] - true.u, line["v"] - true.v) <= radius_px:
                right_frames[true.id].add(f)
                first_right.setdefault(true.id, f)
                errors.append(math.hypot(line["x"] - true.x, line["y"] - true.y))
                continue
            wrong += 1
            if len(dpx) and float(np.min(np.hypot(dpx[:, 0] - line["u"], dpx[:, 1] - line["v"]))) <= radius_px:
                at_dist += 1
    frames_to_id: dict[str, int | None] = {}
    visible_after = missed_after = 0
    for rid in ids:
        if rid not in first_right:
            frames_to_id[rid] = None if rid in first_visible else 0
            if recall_from is None:
                continue
        else:
            frames_to_id[rid] = first_right[rid] - first_visible.get(rid, first_right[rid])
        start = recall_from if recall_from is not None else first_right[rid]
        for f in range(start, len(truth)):
            row = next(r for r in truth[f] if r.id == rid)
            if row.visible:
                visible_after += 1
                if f not in right_frames[rid]:
                    missed_after += 1
    err = np.array(errors) if errors else np.array([math.nan])
    return Quality(
        robots=len(ids), identified=len(first_right), frames_to_id=frames_to_id,
        recall=1.0 - missed_after / visible_after if visible_after else 0.0,
        visible_after_id=visible_after, missed_after_id=missed_after, lines=n_lines, wrong=wrong,
        at_distractors=at_dist, world_err_median_m=float(np.median(err)), world_err_p95_m=float(np.percentile(err, 95)),
    )
