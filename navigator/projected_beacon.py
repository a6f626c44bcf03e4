"""The beacon a navigator projects: its epochs (where and what, since and until), the geometry and
brightness shown now, a change of size or brightness under way, and where its disks really land.

Pure but for the projector it drives: the daemon gives it the clocks' readings, announces the
epochs it returns, and decides when a change may be asked (docs/navigator.md, "epochs").
"""

from __future__ import annotations

import dataclasses
from typing import Any

import cv2
import numpy as np

from navigator.beacon_area import area_in_global, area_outline_in_beacon, polygon_wkt
from navigator.beacon_shape import scaled, schedule
from navigator.config import NavigatorConfig
from navigator.keystone import beacon_as_projected
from navigator.projector import Colour, Projector, Shown
from swarm.core.beacon import BeaconGeometry
from swarm.core.beacon_epochs import Epoch, EpochHistory
from swarm.core.camera import UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2
from swarm.core.messages import Beacon, Viz, VizItem

OUTLINES_KEPT = 8  # effective-area outlines cached, one per (geometry, ceiling)


class ProjectedBeacon:
    """The configured beacon (``config.a``, ``b``, ``r``: validated here) at ``first`` in G from
    ``since`` (ns; None: projected since before anyone asked), shown by ``projector``."""

    def __init__(self, config: NavigatorConfig, projector: Projector, first: Pose2, since: int | None) -> None:
        self.config = config
        self.projector = projector
        self.base = BeaconGeometry(config.a, config.b, config.r)
        self.geometry = self.base  # projected now (a change switches it at its epoch's end)
        self.brightness = config.projector.brightness
        self.colour: Colour = config.projector.colour
        self.scale = 1.0  # of the configured geometry
        self.epochs = EpochHistory()
        self.epochs.record(Epoch(0, first, since=since, geometry=self.base, ceiling=config.ceiling))
        self._switch: tuple[float, Shown] | None = None  # (monotonic s, what to show then): a change under way
        self._outlines: dict[tuple[BeaconGeometry, float], Any] = {}
        self.reshaped = 0

    @property
    def latest(self) -> Epoch:
        latest = self.epochs.latest
        assert latest is not None  # epoch 0 is recorded at construction
        return latest

    @property
    def beacon_in_global(self) -> Pose2:
        """B in G of the current epoch, where the navigator projects it from."""
        return self.latest.beacon_in_global

    @property
    def changing(self) -> bool:
        """A change of size or brightness is under way (its next epoch announced, the switch to come)."""
        return self._switch is not None

    def show(self, on: bool) -> None:
        self.projector.show(Shown(on, self.geometry, self.brightness, self.colour))

    def switch_if_due(self, now: float) -> None:
        """Show the change under way once its time (monotonic s) has come."""
        if self._switch is not None and now >= self._switch[0]:
            shown = self._switch[1]
            self.projector.show(shown)
            self.geometry, self.brightness, self.colour = shown.geometry, shown.brightness, shown.colour
            self._switch = None

    def requested(self, values: dict[str, float]) -> tuple[BeaconGeometry, float, float, Colour]:
        """What a change asks for (``scale`` of the configured beacon, or ``a``, ``b``, ``r``;
        ``brightness``; ``red``, ``green``, ``blue``): (geometry, brightness, scale, colour);
        ConfigError says why it cannot be."""
        g, scale = self.geometry, self.scale
        if "scale" in values:
            scale = values["scale"]
            g = scaled(self.base, scale)
        elif {"a", "b", "r"} & values.keys():
            g = BeaconGeometry(values.get("a", g.a), values.get("b", g.b), values.get("r", g.r))
            scale = g.a / self.base.a
        brightness = values.get("brightness", self.brightness)
        colour = (values.get("red", self.colour[0]), values.get("green", self.colour[1]),
                  values.get("blue", self.colour[2]))
        for name, v in (("brightness", brightness), *zip(("colour red", "colour green", "colour blue"), colour)):
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name} must be within [0, 1], got {v:g}")
        return g, brightness, scale, colour

    def reshape(self, geometry: BeaconGeometry, brightness: float, scale: float, now_ns: int,
                now: float, colour: Colour | None = None) -> tuple[Epoch, Epoch]:
        """The current epoch ends ``projector.notice`` s from now, the projector switches then, and the
        next epoch (same place, ``geometry``) begins ``projector.latency`` s later: (the ending epoch,
        the next), both to announce now."""
        current = self.latest
        p = self.config.projector
        when = schedule(now_ns, p.notice, p.latency)
        ending = dataclasses.replace(current, until=when.until)
        self.epochs.record(ending)
        following = Epoch(current.number + 1, current.beacon_in_global, since=when.since, geometry=geometry,
                          ceiling=self.config.ceiling)
        self.epochs.record(following)
        self._switch = (now + p.notice, Shown(True, geometry, brightness, colour or self.colour))
        self.scale = scale
        self.reshaped += 1
        return ending, following

    def end_at(self, until: int) -> Epoch:
        """The current epoch ends at ``until`` (ns): a relocation's announcement."""
        ending = dataclasses.replace(self.latest, until=until)
        self.epochs.record(ending)
        return ending

    def begin(self, beacon_in_global: Pose2, since: int) -> Epoch:
        """The next epoch, projected from ``beacon_in_global`` from ``since`` (ns) on, with the geometry shown now."""
        e = Epoch(self.latest.number + 1, beacon_in_global, since=since, geometry=self.geometry,
                  ceiling=self.config.ceiling)
        self.epochs.record(e)
        return e

    def projected(self, e: Epoch) -> Pose2:
        """B in G as epoch ``e``'s beacon really lands: the projector's calibrated keystone
        (``navigator.keystone``) applied to where the navigator projects it from."""
        p = self.config.projector
        return beacon_as_projected(e.geometry or self.base, e.beacon_in_global, self.config.ceiling,
                                   lens_height=p.lens_height, tilt_x=p.tilt_x, tilt_y=p.tilt_y)

    def message(self, t: int, epoch: Epoch | None = None) -> Beacon:
        """The announcement at ``t`` (ns) of ``epoch`` (default: the latest), where its beacon lands."""
        c, e = self.config, epoch or self.latest
        g = e.geometry or self.base
        return Beacon(t=t, ceiling=c.ceiling, a=g.a, b=g.b, r=g.r, pose=list(self.projected(e).as_tuple()),
                      epoch=e.number, since=e.since, until=e.until, navigator=c.id)

    def _outline(self, geometry: BeaconGeometry, upward: UpwardCamera) -> Any:
        """The effective area's outline in B for ``upward`` (the robots' camera), one per geometry."""
        key = (geometry, self.config.ceiling)
        outline = self._outlines.get(key)
        if outline is None:
            if len(self._outlines) >= OUTLINES_KEPT:
                self._outlines.clear()
            outline = self._outlines[key] = area_outline_in_beacon(upward, geometry, self.config.ceiling)
        return outline

    def inside(self, points_in_global: list[tuple[float, float]], upward: UpwardCamera) -> list[bool]:
        """Whether each point of G is in the current epoch's effective area (all are, when the area is
        unknown: nothing covered)."""
        e = self.latest
        outline = self._outline(e.geometry or self.base, upward)
        if len(outline) < 3 or not points_in_global:
            return [True] * len(points_in_global)
        contour = np.asarray(outline, np.float32).reshape(-1, 1, 2)
        in_beacon = self.projected(e).inverse().apply(np.asarray(points_in_global, float))
        return [cv2.pointPolygonTest(contour, (float(x), float(y)), False) >= 0 for x, y in in_beacon]

    def area_viz(self, t: int, upward: UpwardCamera) -> Viz:
        """The beacon's effective area for ``upward`` (the robots' camera) and its disks' triangle in G at
        ``t`` (ns; nothing while the beacon is dark), for the observer's page; one outline per geometry."""
        e = self.latest
        if not e.projected_at(t):
            return Viz(t=t, frame="world", items=[])
        geometry = e.geometry or self.base
        outline = self._outline(geometry, upward)
        where = self.projected(e)
        disks = where.apply(geometry.points_in_beacon())
        return Viz(t=t, frame="world", items=[
            VizItem(wkt=polygon_wkt(area_in_global(outline, where)), label=f"{self.config.beacon_id} epoch {e.number}",
                    style={"color": "#4da3ff", "alpha": 0.5}),
            VizItem(wkt=polygon_wkt(disks), style={"color": "#4da3ff"}),
        ])
