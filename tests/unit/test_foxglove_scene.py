"""swarm.recording.foxglove_scene: WKT as Foxglove scene entities, global poses as frame transforms."""

from __future__ import annotations

import math

import pytest

from swarm.core.messages import PoseGlobal, Viz, VizItem
from swarm.recording.foxglove_scene import (
    WORLD_FRAME,
    frame_transform,
    robot_transform,
    scene_update,
    viz_entities,
)


def test_every_geometry_kind_becomes_lines_or_spheres_in_its_frame() -> None:
    msg = Viz(t=3_000_000_005, frame="robot", items=[
        VizItem(wkt="LINESTRING (0 0, 0.3 0.1, 0.6 0.4)", style={"color": "#ff0000", "width": 3}),
        VizItem(wkt="POLYGON ((0 0, 1 0, 1 1, 0 0), (0.2 0.2, 0.4 0.2, 0.3 0.3, 0.2 0.2))", style={"alpha": 0.5}),
        VizItem(wkt="MULTIPOINT ((1 1), (2 2))"),
        VizItem(wkt="GEOMETRYCOLLECTION (POINT (0 1), LINESTRING (0 0, 1 1))"),
        VizItem(wkt="not wkt")])
    entities, bad = viz_entities(msg, "r1", "plan")
    assert bad == 1
    assert [e["id"] for e in entities] == ["r1/plan/0", "r1/plan/1", "r1/plan/2", "r1/plan/3"]
    assert all(e["frame_id"] == "r1" for e in entities)  # robot frame: placed by the robot's transform
    line, poly, points, mixed = entities
    (strip,) = line["lines"]
    assert strip["type"] == "LineStrip" and strip["points"] == [(0, 0), (0.3, 0.1), (0.6, 0.4)]
    assert strip["rgba"][:3] == (1.0, 0.0, 0.0) and strip["thickness"] == 3
    assert [(ring["type"], len(ring["points"])) for ring in poly["lines"]] == [("LineLoop", 3)] * 2  # not closed twice
    assert poly["lines"][0]["rgba"][3] == 0.5
    assert [(sp["x"], sp["y"]) for sp in points["spheres"]] == [(1, 1), (2, 2)] and not points["lines"]
    assert len(mixed["spheres"]) == 1 and len(mixed["lines"]) == 1
    world, _ = viz_entities(Viz(t=1, frame="world", items=[VizItem(wkt="POINT (1 2)")]), "n1", "beacon_area")
    assert world[0]["frame_id"] == WORLD_FRAME
    assert len(scene_update(entities, msg.t).encode()) > 100  # the SDK's message, encoded for the wire


def test_a_global_pose_is_the_transform_from_g_to_the_robot() -> None:
    pose = PoseGlobal(t=7, x=1.5, y=-0.5, theta=math.pi / 2)
    parent, child, translation, (qx, qy, qz, qw) = robot_transform("r2", pose)
    assert (parent, child, translation) == (WORLD_FRAME, "r2", (1.5, -0.5, 0.0))
    assert (qx, qy) == (0.0, 0.0) and qz == pytest.approx(math.sqrt(0.5)) and qw == pytest.approx(math.sqrt(0.5))
    assert frame_transform("r2", pose).encode()
