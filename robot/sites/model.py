"""The sites map in memory: sites, their reference images and templates, and the edges between
sites (the topological map: how a robot gets from one site to the next). Pure.

A template is a K x K sub-image of a reference, kept as its position: (x, y) = its top-left
pixel in the reference (image frame I: x column, y row), and K. A site has one or more
references (the same place learned again, e.g. under other lighting); every reference of a
map has the map's image size.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from swarm.core.errors import SitesError

U8Image = npt.NDArray[np.uint8]
NAME_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")

# pixel defaults of the contract, for 320-pixel-wide images; they scale with the width
DEFAULT_WIDTH = 320
DEFAULT_SHIFT = 32
DEFAULT_SIZE = 64
DEFAULT_TEMPLATES = 3
DEFAULT_AGREE = 8  # strict rule: pixels within which matched templates' shifts must agree


def scaled_default(value: int, width: int) -> int:
    """A pixel default given for 320-pixel-wide images, scaled to an image ``width`` pixels wide."""
    return max(1, round(value * width / DEFAULT_WIDTH))


def check_name(name: str) -> str:
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise SitesError(f"invalid site name {name!r}: must match [A-Za-z0-9_-]{{1,64}}")
    return name


@dataclass(frozen=True)
class Template:
    """A K x K sub-image of a reference at (x, y), its top-left pixel."""

    x: int
    y: int
    k: int

    def as_list(self) -> list[int]:
        return [self.x, self.y, self.k]


@dataclass(frozen=True, eq=False)
class Reference:
    """One learned view of a site: the grey image (h, w) uint8, its templates, when and by what."""

    image: U8Image
    templates: tuple[Template, ...]
    learned_at: str = ""  # ISO 8601, UTC
    camera: str = ""  # the camera (its camera_info name or the daemon's robot id), free text
    source: str = ""  # the image file or frame it was learned from
    auto: bool = True  # templates chosen automatically (learning may choose them again), not given
    adapted: bool = False  # learned by the robot itself from a confident recognition (robot.sites.adapt)

    def __post_init__(self) -> None:
        if self.image.ndim != 2 or self.image.dtype != np.uint8:
            raise SitesError(f"a reference must be a grey uint8 image, got {self.image.dtype} {self.image.shape}")
        h, w = self.image.shape
        for t in self.templates:
            if not (t.k >= 2 and 0 <= t.x <= w - t.k and 0 <= t.y <= h - t.k):
                raise SitesError(f"template {t.as_list()} does not fit in the {w}x{h} reference")

    def patch(self, template: Template) -> U8Image:
        out: U8Image = np.ascontiguousarray(
            self.image[template.y:template.y + template.k, template.x:template.x + template.k])
        return out


@dataclass(frozen=True)
class Site:
    """A learned place: its references, and (when known) the robot's pose in G where it was learned:
    (x, y, theta), m and rad, from which a robot homed there knows its global pose."""

    name: str
    references: tuple[Reference, ...]
    pose: tuple[float, float, float] | None = None


BEHAVIOURS: dict[str, tuple[str, ...]] = {  # an edge's behaviour -> the parameters it needs
    "go-towards": ("heading_deg", "distance_m"),  # turn by heading_deg from the site's learned heading, drive
    "follow-wall": ("side", "offset_m", "distance_m"),  # side +1: the wall on the left, -1: on the right
    "follow-corridor": ("distance_m",),  # keep to the corridor's middle
}


@dataclass(frozen=True)
class Edge:
    """How a robot gets from site ``src`` to site ``dst``: a behaviour started at ``src``'s learned
    pose (``BEHAVIOURS``: its parameters, numbers), and the length it takes (m, measured on
    ``measured`` drives, or given), by which routes are planned. Edges are directed: the way back
    is an edge of its own (another heading, the wall on the other side)."""

    src: str
    dst: str
    behaviour: str
    params: tuple[tuple[str, float], ...]
    length_m: float
    measured: int = 1  # drives the length is the mean of (0: given by hand)

    def __post_init__(self) -> None:
        check_name(self.src)
        check_name(self.dst)
        if self.src == self.dst:
            raise SitesError(f"an edge joins two sites, got {self.src!r} to itself")
        need = BEHAVIOURS.get(self.behaviour)
        if need is None:
            raise SitesError(f"edge {self.src} -> {self.dst}: unknown behaviour {self.behaviour!r} "
                             f"(one of {', '.join(BEHAVIOURS)})")
        given = dict(self.params)
        if sorted(given) != sorted(need) or len(given) != len(self.params):
            raise SitesError(f"edge {self.src} -> {self.dst}: {self.behaviour} takes {', '.join(need)}, "
                             f"got {', '.join(given) or 'none'}")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in given.values()):
            raise SitesError(f"edge {self.src} -> {self.dst}: parameters must be finite numbers")
        if "side" in given and given["side"] not in (-1, 1):
            raise SitesError(f"edge {self.src} -> {self.dst}: side is +1 (wall on the left) or -1 (on the right)")
        if not (isinstance(self.measured, int) and 0 <= self.measured <= 10**6):
            raise SitesError(f"edge {self.src} -> {self.dst}: measured must be a count >= 0, got {self.measured!r}")
        if not (isinstance(self.length_m, (int, float)) and math.isfinite(self.length_m) and 0 < self.length_m <= 1e4):
            raise SitesError(f"edge {self.src} -> {self.dst}: length_m must be in (0, 10000] m, got {self.length_m}")

    @property
    def param(self) -> dict[str, float]:
        return dict(self.params)


@dataclass(frozen=True)
class SitesMap:
    """Every site of a map, in the order they were learned; all images are ``width`` x ``height``."""

    width: int = 0
    height: int = 0
    sites: dict[str, Site] = field(default_factory=dict)
    edges: tuple[Edge, ...] = ()  # at most one per (src, dst), between sites of the map

    @property
    def empty(self) -> bool:
        return not self.sites

    def check_size(self, width: int, height: int, what: str) -> None:
        if not self.empty and (width, height) != (self.width, self.height):
            raise SitesError(f"{what} is {width}x{height} but the map's images are {self.width}x{self.height}")

    def learned(self, name: str, reference: Reference, mode: Literal["new", "force", "add"] = "new") -> SitesMap:
        """A new map with ``reference`` as site ``name``'s: ``new`` (an existing name is an error),
        ``force`` (replaces the site's references), ``add`` (one more reference of the site)."""
        check_name(name)
        h, w = reference.image.shape
        self.check_size(w, h, "the image")
        sites = dict(self.sites)
        old = sites.get(name)
        if old is not None and mode == "new":
            raise SitesError(f"site {name!r} exists already: --force to replace it, --add for another reference")
        if old is not None and mode == "add":
            sites[name] = replace(old, references=(*old.references, reference))  # where it was learned stays
        else:
            sites[name] = Site(name, (reference,))
        return SitesMap(width=w, height=h, sites=sites, edges=self.edges)

    def with_pose(self, name: str, pose: tuple[float, float, float] | None) -> SitesMap:
        """A new map in which site ``name`` was learned at ``pose`` in G (None: not known)."""
        site = self.sites.get(name)
        if site is None:
            raise SitesError(f"no site {name!r} in the map")
        if pose is not None and not (len(pose) == 3 and all(math.isfinite(v) and abs(v) <= 1e5 for v in pose)):
            raise SitesError(f"site {name!r}: a pose is 3 finite numbers x, y, theta, got {pose!r}")
        fixed = None if pose is None else (float(pose[0]), float(pose[1]), float(pose[2]))
        return replace(self, sites={**self.sites, name: replace(site, pose=fixed)})

    def with_edge(self, edge: Edge) -> SitesMap:
        """A new map with ``edge``, replacing the edge from the same site to the same site."""
        for end in (edge.src, edge.dst):
            if end not in self.sites:
                raise SitesError(f"edge {edge.src} -> {edge.dst}: no site {end!r} in the map")
        kept = tuple(e for e in self.edges if (e.src, e.dst) != (edge.src, edge.dst))
        return replace(self, edges=(*kept, edge))

    def without_edge(self, src: str, dst: str) -> SitesMap:
        kept = tuple(e for e in self.edges if (e.src, e.dst) != (src, dst))
        if len(kept) == len(self.edges):
            raise SitesError(f"no edge {src} -> {dst} in the map")
        return replace(self, edges=kept)
