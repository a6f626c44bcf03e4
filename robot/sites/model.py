"""The sites map in memory: sites, their reference images and templates. Pure.

A template is a K x K sub-image of a reference, kept as its position: (x, y) = its top-left
pixel in the reference (image frame I: x column, y row), and K. A site has one or more
references (the same place learned again, e.g. under other lighting); every reference of a
map has the map's image size.
"""

from __future__ import annotations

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
    name: str
    references: tuple[Reference, ...]


@dataclass(frozen=True)
class SitesMap:
    """Every site of a map, in the order they were learned; all images are ``width`` x ``height``."""

    width: int = 0
    height: int = 0
    sites: dict[str, Site] = field(default_factory=dict)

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
            sites[name] = replace(old, references=(*old.references, reference))
        else:
            sites[name] = Site(name, (reference,))
        return SitesMap(width=w, height=h, sites=sites)
