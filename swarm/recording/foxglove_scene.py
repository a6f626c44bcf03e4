"""What robots draw (WKT on ``robot/{id}/viz/{layer}``, ``navigator/{id}/viz/{layer}``) as
Foxglove scene entities, and their global poses as the frame transforms that place them. Pure.

A viz message becomes one ``foxglove.SceneUpdate`` with one entity per item: a line strip for a
LineString, a closed loop per ring of a Polygon, a small sphere per Point (the parts of a
multi-geometry or collection each so), in frame ``G`` for a world-frame message and in the
robot's own frame (its id) for a robot-frame one. Each ``robot/{id}/pose/global`` becomes the
``foxglove.FrameTransform`` from ``G`` to that robot's frame, so Foxglove's 3D panel places the
robot-frame geometry where the robot is. Items whose WKT does not parse are left out (counted).

The scene is built as plain data first (``viz_entities``: dicts of the SceneEntity fields, points
as (x, y)), then as the SDK's messages (``scene_update``), which can only be encoded, not read.
``derived`` gives a sample's message for the 3D panel and its topic, for the live bridge and the
recorder alike.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any

import foxglove.messages as fm
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from swarm.core.messages import PoseGlobal, Viz, VizItem
from swarm.core.schema import decode

WORLD_FRAME = "G"
POINT_SIZE_M = 0.03
DEFAULT_RGBA = (0.2, 0.8, 1.0, 1.0)
VIZ_KINDS = frozenset({"robot_viz", "navigator_viz"})
TF_TOPIC = "/tf"
DERIVED_KINDS = VIZ_KINDS | {"robot_pose_global"}


def _stamp(t_ns: int) -> fm.Timestamp:
    return fm.Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def _rgba(style: dict[str, Any] | None) -> tuple[float, float, float, float]:
    text = str((style or {}).get("color", ""))
    r, g, b, a = DEFAULT_RGBA
    if text.startswith("#") and len(text) in (4, 7):
        digits = text[1:] if len(text) == 7 else "".join(c * 2 for c in text[1:])
        with contextlib.suppress(ValueError):  # not hex: the default colour
            r, g, b = (int(digits[i:i + 2], 16) / 255.0 for i in (0, 2, 4))
    alpha = (style or {}).get("alpha")
    if isinstance(alpha, (int, float)) and math.isfinite(alpha):
        a = max(0.0, min(1.0, float(alpha)))
    return r, g, b, a


def _parts(geom: BaseGeometry) -> list[BaseGeometry]:
    if hasattr(geom, "geoms"):
        return [p for g in geom.geoms for p in _parts(g)]
    return [geom]


def item_entity(item: VizItem, entity_id: str, frame_id: str) -> dict[str, Any] | None:
    """One viz item as a scene entity's fields; None when its WKT does not parse. ``lines``:
    {type: LineStrip/LineLoop, points, rgba, thickness}; ``spheres``: {x, y, rgba}."""
    try:
        geom = shapely.from_wkt(item.wkt)
    except shapely.errors.GEOSException:
        return None
    rgba = _rgba(item.style)
    width = (item.style or {}).get("width", 2)
    thickness = float(width) if isinstance(width, (int, float)) and math.isfinite(width) else 2.0
    lines: list[dict[str, Any]] = []
    spheres: list[dict[str, Any]] = []
    for part in _parts(geom):
        if part.is_empty:
            continue
        if isinstance(part, Point):
            spheres.append({"x": float(part.x), "y": float(part.y), "rgba": rgba})
        elif isinstance(part, Polygon):
            for ring in (part.exterior, *part.interiors):
                lines.append({"type": "LineLoop", "points": [(float(x), float(y)) for x, y in list(ring.coords)[:-1]],
                              "rgba": rgba, "thickness": thickness})
        else:  # LineString, LinearRing
            lines.append({"type": "LineStrip", "points": [(float(x), float(y)) for x, y in part.coords],
                          "rgba": rgba, "thickness": thickness})
    return {"id": entity_id, "frame_id": frame_id, "lines": lines, "spheres": spheres}


def viz_entities(msg: Viz, owner: str, layer: str) -> tuple[list[dict[str, Any]], int]:
    """A viz message of ``owner`` (a robot or navigator id) as scene entities' fields, and how many
    of its items were left out (WKT that does not parse)."""
    frame = owner if msg.frame == "robot" else WORLD_FRAME
    entities, bad = [], 0
    for n, item in enumerate(msg.items):
        e = item_entity(item, f"{owner}/{layer}/{n}", frame)
        if e is None:
            bad += 1
        else:
            entities.append(e)
    return entities, bad


def _colour(rgba: tuple[float, float, float, float]) -> fm.Color:
    return fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def scene_update(entities: list[dict[str, Any]], t_ns: int) -> fm.SceneUpdate:
    """``viz_entities``' entities as the SDK's SceneUpdate at ``t_ns``."""
    still = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    size = fm.Vector3(x=POINT_SIZE_M, y=POINT_SIZE_M, z=POINT_SIZE_M)
    kinds = {"LineStrip": fm.LinePrimitiveLineType.LineStrip, "LineLoop": fm.LinePrimitiveLineType.LineLoop}
    return fm.SceneUpdate(entities=[fm.SceneEntity(
        timestamp=_stamp(t_ns), frame_id=e["frame_id"], id=e["id"], frame_locked=True,
        lines=[fm.LinePrimitive(type=kinds[ln["type"]], thickness=ln["thickness"], scale_invariant=True,
                                color=_colour(ln["rgba"]), points=[fm.Point3(x=x, y=y, z=0.0) for x, y in ln["points"]])
               for ln in e["lines"]],
        spheres=[fm.SpherePrimitive(pose=fm.Pose(position=fm.Vector3(x=sp["x"], y=sp["y"], z=0.0), orientation=still),
                                    size=size, color=_colour(sp["rgba"])) for sp in e["spheres"]])
        for e in entities])


def robot_transform(robot: str, pose: PoseGlobal) -> tuple[str, str, tuple[float, float, float],
                                                           tuple[float, float, float, float]]:
    """G to the robot's frame at its global pose: (parent, child, translation, rotation quaternion
    x, y, z, w; z up, the heading a turn about z)."""
    half = pose.theta / 2.0
    return WORLD_FRAME, robot, (pose.x, pose.y, 0.0), (0.0, 0.0, math.sin(half), math.cos(half))


def frame_transform(robot: str, pose: PoseGlobal) -> fm.FrameTransform:
    """``robot_transform`` as the SDK's FrameTransform."""
    parent, child, (x, y, z), (qx, qy, qz, qw) = robot_transform(robot, pose)
    return fm.FrameTransform(timestamp=_stamp(pose.t), parent_frame_id=parent, child_frame_id=child,
                             translation=fm.Vector3(x=x, y=y, z=z), rotation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw))


@dataclass(frozen=True)
class Derived:
    """A sample's message for the 3D panel, its topic and time, and the viz items left out."""

    topic: str
    message: fm.SceneUpdate | fm.FrameTransform
    t_ns: int
    items_skipped: int = 0


def derived_topic(kind: str | None, key: str) -> str | None:
    """The topic of the 3D panel's message for a sample of key ``kind`` (None: there is none)."""
    if kind in VIZ_KINDS:
        return f"{key}/scene"
    return TF_TOPIC if kind == "robot_pose_global" else None


def derived(kind: str | None, ids: dict[str, str], key: str, payload: bytes) -> Derived | None:
    """A viz sample's scene update, or a global pose's frame transform (None for any other kind);
    SchemaError when the payload is not its message."""
    if kind in VIZ_KINDS:
        msg = decode(Viz, payload, key)
        entities, bad = viz_entities(msg, ids.get("robot") or ids.get("navigator", ""), ids["layer"])
        return Derived(f"{key}/scene", scene_update(entities, msg.t), msg.t, bad)
    if kind == "robot_pose_global":
        pose = decode(PoseGlobal, payload, key)
        return Derived(TF_TOPIC, frame_transform(ids["robot"], pose), pose.t)
    return None
