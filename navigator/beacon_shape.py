"""Changing the projected beacon's size or brightness safely, and when to. Pure.

A change is a new epoch at the same place (``swarm.core.beacon_epochs``): the old epoch ends
``notice`` seconds after the request (announced at once), the projector switches images then, and
the new epoch begins ``latency`` seconds later (the projector's own delay to light the new image:
frames in between are of neither epoch, so none is located with the wrong geometry). Robots learn
the new geometry before its first frame; no frame of the old is read with it.

The adaptive policy (``adaptive.*``): a smaller beacon is in view from farther away (a larger
effective area, ``swarm coverage``: 3.30 m² at a=0.45, b=0.30 against 3.86 m² at two thirds of
that) at the cost of a shorter baseline (less accurate fixes). When a robot is farther than ``far``
metres from B's origin the navigator projects the beacon at ``scale``; once every robot is within
``near`` metres it projects the full beacon again.

Against room light (``adaptive.fix_rate``): a camera that adapts its exposure to a brighter ceiling
leaves the disks fewer grey levels above it, and a dim beacon stops giving fixes (measured:
``bench/brightness.py``). When fewer than half the robots the navigator serves fix at ``fix_rate``
per second or more (a robot that lost its fix counts as not fixing), it raises the brightness by
``brightness_step``, up to the projector's full output; it never lowers it by itself (a lower
brightness that loses the robots would not show it why).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from swarm.core.beacon import BeaconGeometry


@dataclass(frozen=True)
class Schedule:
    """When (ns, the wall clock of the announcements) the old epoch ends and the new begins."""

    until: int
    since: int


def schedule(now_ns: int, notice: float, latency: float) -> Schedule:
    until = now_ns + round(notice * 1e9)
    return Schedule(until, until + round(latency * 1e9))


def scaled(base: BeaconGeometry, scale: float) -> BeaconGeometry:
    """The beacon ``scale`` times the size of ``base`` (disks and spacing alike)."""
    return BeaconGeometry(base.a * scale, base.b * scale, base.r * scale)


@dataclass(frozen=True)
class AdaptiveParams:
    far: float = 0.0  # m from B's origin beyond which a robot asks for the small beacon (0: never)
    near: float = 0.6  # m within which every robot must be to return to the full beacon
    scale: float = 0.67  # the small beacon's size, of the full one's


def adaptive_brightness(rates: Iterable[float | None], current: float, fix_rate: float, step: float) -> float | None:
    """The brightness the policy wants, when it differs from ``current``; None to keep it. ``rates``:
    each served robot's fixes per second (None: not fixing, its pose lost)."""
    r = list(rates)
    if fix_rate <= 0 or not r or current >= 1.0:
        return None
    fixing = sum(1 for x in r if x is not None and x >= fix_rate)
    return min(1.0, current + step) if fixing < len(r) / 2 else None


def adaptive_scale(distances: Iterable[float], current: float, p: AdaptiveParams) -> float | None:
    """The scale the policy wants, when it differs from ``current``; None to keep it."""
    if p.far <= 0:
        return None
    d = [x for x in distances if math.isfinite(x)]
    if not d:
        return None
    if current == 1.0 and max(d) > p.far:
        return p.scale
    if current != 1.0 and max(d) < p.near:
        return 1.0
    return None
