"""observer.declutter: labels that never overlap, however the robots crowd, and the overlay's use of it."""

from __future__ import annotations

import itertools
import math

import numpy as np

from observer.declutter import Label, place_labels
from observer.homography import calibrate_homography
from observer.overlay import DrawStats, draw_overlay


def overlapping(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def test_100_crowded_labels_never_overlap_and_the_hidden_are_the_lower_priority() -> None:
    rng = np.random.default_rng(5)
    labels = [Label(f"r{i}", float(u), float(v), 40.0, 30.0, priority=float(i % 3))
              for i, (u, v) in enumerate(rng.uniform([20, 20], [620, 460], size=(100, 2)))]
    places = place_labels(labels, 640, 480)
    boxes = [b for b in places.values() if b is not None]
    assert not any(overlapping(a, b) for a, b in itertools.combinations(boxes, 2))
    hidden = [lab for lab in labels if places[lab.key] is None]
    assert 0 < len(hidden) < 100  # crowded: some hidden, most shown
    shown_top = sum(1 for lab in labels if lab.priority == 2 and places[lab.key] is not None)
    shown_low = sum(1 for lab in labels if lab.priority == 0 and places[lab.key] is not None)
    assert shown_top > shown_low  # the more to show, the earlier a place


def test_sparse_labels_go_right_of_their_led_and_move_left_at_the_frame_edge() -> None:
    places = place_labels([Label("a", 100, 100, 50, 20), Label("b", 630, 300, 50, 20)], 640, 480)
    assert places["a"] is not None and places["a"][0] == 115
    assert places["b"] is not None and places["b"][2] == 615  # left of it: the right would leave the frame


class _Robot:
    def __init__(self, rid: str, u: float, v: float, x: float, y: float) -> None:
        self.id, self.u, self.v, self.x, self.y, self.theta = rid, u, v, x, y, 0.0


def test_the_overlay_of_100_robots_hides_labels_rather_than_stack_them() -> None:
    H = calibrate_homography(np.array([[0, 0], [640, 0], [640, 480], [0, 480]], float),
                             np.array([[0, 0], [3.2, 0], [3.2, 2.4], [0, 2.4]], float))
    robots = [_Robot(f"r{i}", 200 + 25 * (i % 10) + 3 * math.sin(i), 150 + 18 * (i // 10), 0.0, 0.0)
              for i in range(100)]  # 25 x 18 px apart: no room for every label
    stats = DrawStats()
    out = draw_overlay(np.zeros((480, 640, 3), np.uint8), H_image_to_world=H, robots=robots, stats=stats)  # type: ignore[arg-type]
    assert out.shape == (480, 640, 3) and 0 < stats.labels_hidden < 100
