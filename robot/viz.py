"""What a robot shows about itself: log lines, symbols, and geometry as Well-Known Text.

The API for behaviour code (the observer draws what it publishes over the live video):

    viz = RobotViz(session=session, keys=keys, robot_id="r1")
    viz.log("found the target")                                  # robot/r1/log
    viz.symbol("belief", bars=[0.1, 0.7, 0.2], labels=["A", "B", "C"])   # robot/r1/symbol/belief
    viz.show("plan", [item("LINESTRING (0 0, 0.3 0.1)", style=Style(color="#00aaff"), label="plan")])
    viz.show("targets", [item(Point(1.2, 0.8))], frame="world")  # robot/r1/viz/targets

Geometry is in the robot's own frame R (x forward, y left, metres) unless ``frame="world"``
(the global frame G). A layer is a named class the observer can hide, recolour or fade.
WKT is parsed and checked with shapely: an invalid or unsupported geometry raises VizError with
the reason, before anything is sent.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
import shapely.wkt
import zenoh
from shapely.geometry.base import BaseGeometry

from swarm.core.errors import VizError
from swarm.core.geometry import FloatArray
from swarm.core.keys import Keys
from swarm.core.messages import Log, Symbol, Viz, VizItem
from swarm.core.runtime import msgpack_publisher
from swarm.core.schema import encode

KINDS = ("Point", "LineString", "Polygon", "MultiPoint", "MultiLineString", "MultiPolygon", "GeometryCollection")
COLOUR_RE = re.compile(r"^#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")


@dataclass(frozen=True)
class Style:
    """How an item is drawn: colour ``#rgb``/``#rrggbb``, opacity 0..1, line width in pixels."""

    color: str | None = None  # None: the robot's own colour
    alpha: float = 1.0
    width: float = 2.0
    fill: bool = False  # polygons: filled (at alpha / 3) or outlined

    def __post_init__(self) -> None:
        if self.color is not None and not COLOUR_RE.match(self.color):
            raise VizError(f"colour {self.color!r} must be #rgb or #rrggbb")
        if not 0.0 <= self.alpha <= 1.0:
            raise VizError(f"alpha {self.alpha} must be within [0, 1]")
        if not (math.isfinite(self.width) and self.width > 0):
            raise VizError(f"width {self.width} must be a positive number of pixels")

    def as_map(self) -> dict[str, object]:
        out: dict[str, object] = {"alpha": self.alpha, "width": self.width, "fill": self.fill}
        if self.color is not None:
            out["color"] = self.color
        return out


def parse_wkt(wkt: str) -> BaseGeometry:
    """Parse and check WKT: a supported kind, finite coordinates, valid polygons."""
    try:
        geometry = shapely.wkt.loads(wkt)
    except Exception as exc:  # shapely raises GEOSException / ShapelyError subclasses
        raise VizError(f"invalid WKT {wkt[:60]!r}: {str(exc).splitlines()[0]}") from None
    return check_geometry(geometry)


def check_geometry(geometry: BaseGeometry) -> BaseGeometry:
    if geometry.geom_type not in KINDS:
        raise VizError(f"geometry kind {geometry.geom_type} is not supported ({', '.join(KINDS)})")
    coords = shapely.get_coordinates(geometry)
    if coords.size and not np.all(np.isfinite(coords)):
        raise VizError(f"{geometry.geom_type} has non-finite coordinates")
    if not geometry.is_valid:
        raise VizError(f"invalid {geometry.geom_type}: {shapely.is_valid_reason(geometry)}")
    return geometry


def item(geometry: str | BaseGeometry, *, style: Style | None = None, label: str | None = None) -> VizItem:
    """One drawable item from WKT text or a shapely geometry, checked."""
    geom = parse_wkt(geometry) if isinstance(geometry, str) else check_geometry(geometry)
    return VizItem(wkt=geom.wkt, style=None if style is None else style.as_map(), label=label)


def ellipse_polygon(cov_xy: FloatArray, *, centre: tuple[float, float] = (0.0, 0.0), sigmas: float = 2.45,
                    points: int = 32) -> str:
    """WKT polygon of the ``sigmas`` ellipse of a 2x2 covariance (2.45 sigma: 95 % in 2-D)."""
    vals, vecs = np.linalg.eigh(np.asarray(cov_xy, dtype=np.float64).reshape(2, 2))
    radii = sigmas * np.sqrt(np.clip(vals, 1e-12, None))
    angles = np.linspace(0.0, 2 * math.pi, points, endpoint=False)
    circle = np.column_stack((np.cos(angles) * radii[0], np.sin(angles) * radii[1]))
    pts = circle @ vecs.T + np.asarray(centre)
    ring = ", ".join(f"{x:.5f} {y:.5f}" for x, y in [*pts, pts[0]])
    return f"POLYGON (({ring}))"


class RobotViz:
    """Publishes one robot's logs, symbols and geometry layers."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, robot_id: str,
                 clock: Callable[[], int] = time.time_ns) -> None:
        self.session = session
        self.keys = keys
        self.robot_id = robot_id
        self.clock = clock
        self._log = msgpack_publisher(session, keys.robot_log(robot_id))
        self._pubs: dict[str, zenoh.Publisher] = {}

    def _pub(self, key: str) -> zenoh.Publisher:
        pub = self._pubs.get(key)
        if pub is None:
            pub = self._pubs[key] = msgpack_publisher(self.session, key)
        return pub

    def log(self, text: str, level: Literal["debug", "info", "warning", "error"] = "info") -> None:
        self._log.put(encode(Log(t=self.clock(), level=level, text=text)))

    def show(self, layer: str, items: Iterable[VizItem], *, frame: Literal["robot", "world"] = "robot") -> None:
        """Replace what layer ``layer`` shows with ``items`` (an empty list clears it)."""
        msg = Viz(t=self.clock(), frame=frame, items=list(items))
        self._pub(self.keys.robot_viz(self.robot_id, layer)).put(encode(msg))

    def symbol(self, name: str, *, text: str | None = None, bars: Sequence[float] | None = None,
               labels: Sequence[str] | None = None, gauge: float | None = None, lo: float = 0.0,
               hi: float = 1.0) -> None:
        """Show a state name (``text``), a bar chart (``bars``) or a ``gauge`` next to the robot."""
        given = [k for k, v in (("text", text), ("bars", bars), ("gauge", gauge)) if v is not None]
        if len(given) != 1:
            raise VizError(f"symbol {name!r}: give exactly one of text, bars, gauge (got {given or 'none'})")
        values: list[float] | None = None
        if bars is not None:
            values = [float(v) for v in bars]
        elif gauge is not None:
            values = [float(gauge)]
        if values is not None and not all(math.isfinite(v) for v in values):
            raise VizError(f"symbol {name!r}: values must be finite, got {values}")
        msg = Symbol(t=self.clock(), kind=given[0], text=text, values=values,  # type: ignore[arg-type]
                     labels=None if labels is None else list(labels), lo=lo, hi=hi)
        self._pub(self.keys.robot_symbol(self.robot_id, name)).put(encode(msg))

    def close(self) -> None:
        for pub in [self._log, *self._pubs.values()]:
            pub.undeclare()
        self._pubs.clear()
