"""Place recognition's messages (additions, docs/sites.md): ``robot/{id}/site``,
``robot/{id}/pose/site`` and the answer of ``robot/{id}/site/learn``. Same wire rules as
``swarm.core.messages``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, ClassVar, Literal

from swarm.core.schema import ANGLE, COUNT, POS, TIME, Float, Schema, Time, length, within


@dataclass(frozen=True)
class SiteRecognition(Schema):
    """``robot/{id}/site``: which learned site the robot's upward camera shows; ``t`` is the frame's
    exposure time. ``site`` None: no site (every score NIL, or ambiguous: ``reason``); ``scores``
    by site, None for NIL; ``lost``: the beacon was lost then (published every ``sites.period``
    while it is; a query answers at any time)."""

    MAX_BYTES: ClassVar[int] = 256 * 1024
    t: Annotated[Time, TIME]
    site: Annotated[str, length(64)] | None = None
    scores: Annotated[dict[str, Float | None], length(4096)] = field(default_factory=dict)
    method: Literal["F", "S", "S2"] = "S2"
    ms: Annotated[float, within(0.0, 1e7)] = 0.0
    reason: Annotated[str, length(512)] = ""
    lost: bool = False


@dataclass(frozen=True)
class PoseSite(Schema):
    """``robot/{id}/pose/site`` (an addition): the robot's pose in G from a site it homed at: the
    site's learned pose (the map's) composed with the homing estimate; ``t`` the view's time,
    ``offset`` the robot's pose in the site's learned pose frame [x, y, theta] (m, rad). Published
    once per homing: its age is the reader's now minus ``t``."""

    t: Annotated[Time, TIME]
    site: Annotated[str, length(64)]
    x: Annotated[float, POS]
    y: Annotated[float, POS]
    theta: Annotated[float, ANGLE]
    offset: Annotated[list[Float], length(3)] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass(frozen=True)
class SiteLearned(Schema):
    """The answer of ``robot/{id}/site/learn?name=NAME``: the newest frame stored as site NAME's
    reference, its templates [[x, y, K], ...] (pixels of the map's images), how many references the
    site has now, and the other sites whose automatic templates were chosen again."""

    t: Annotated[Time, TIME]
    site: Annotated[str, length(64)]
    templates: Annotated[list[list[int]], length(64)] = field(default_factory=list)
    references: Annotated[int, COUNT] = 1
    rechosen: Annotated[list[str], length(4096)] = field(default_factory=list)
