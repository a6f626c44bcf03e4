"""Robot-side viz: WKT checking, styles, and the demo robots' state layers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely.wkt

from robot.behaviour import Drive
from robot.self_report import neighbours_layer, path_layer, uncertainty_layer
from robot.viz import Style, ellipse_polygon, item, parse_wkt
from swarm.core.errors import VizError
from swarm.core.geometry import Pose2


@pytest.mark.parametrize("wkt", [
    "POINT (1 2)", "LINESTRING (0 0, 1 1)", "POLYGON ((0 0, 1 0, 1 1, 0 0))", "MULTIPOINT ((0 0), (1 1))",
    "MULTILINESTRING ((0 0, 1 1), (2 2, 3 3))", "MULTIPOLYGON (((0 0, 1 0, 1 1, 0 0)))",
    "GEOMETRYCOLLECTION (POINT (1 1), LINESTRING (0 0, 1 0))",
])
def test_supported_kinds_round_trip(wkt: str) -> None:
    out = item(wkt, style=Style(color="#00aaff", alpha=0.5, width=3.0), label="x")
    assert shapely.wkt.loads(out.wkt).equals(shapely.wkt.loads(wkt))
    assert out.style == {"color": "#00aaff", "alpha": 0.5, "width": 3.0, "fill": False} and out.label == "x"


@pytest.mark.parametrize(("wkt", "needle"), [
    ("POINT (1", "invalid WKT"),
    ("CIRCLE (0 0, 1)", "invalid WKT"),
    ("POLYGON ((0 0, 1 1, 1 0, 0 1, 0 0))", "Self-intersection"),
    ("LINEARRING (0 0, 1 0, 1 1, 0 0)", "not supported"),
    ("POINT (nan 1)", "non-finite"),
])
def test_bad_wkt_is_refused_with_the_reason(wkt: str, needle: str) -> None:
    with pytest.raises(VizError, match=needle):
        parse_wkt(wkt)


@pytest.mark.parametrize("kwargs", [{"color": "red"}, {"color": "#12345"}, {"alpha": 1.5}, {"width": 0.0}])
def test_bad_styles_are_refused(kwargs: dict) -> None:
    with pytest.raises(VizError):
        Style(**kwargs)


def test_ellipse_has_the_covariance_axes() -> None:
    cov = np.array([[0.04**2, 0.0], [0.0, 0.01**2]])  # sigma 4 cm along x, 1 cm along y
    poly = shapely.wkt.loads(ellipse_polygon(cov, sigmas=1.0, points=64))
    xmin, _ymin, xmax, ymax = poly.bounds
    assert xmax == pytest.approx(0.04, rel=1e-3) and ymax == pytest.approx(0.01, rel=1e-2)
    assert xmin == pytest.approx(-0.04, rel=1e-3)


def test_uncertainty_turns_into_the_robot_frame() -> None:
    cov_b = np.diag([0.03**2, 0.01**2, 1e-4])  # long along B's x
    [layer] = uncertainty_layer(Pose2(0.2, 0.1, math.pi / 2), cov_b)  # robot faces B's +y
    xmin, ymin, xmax, ymax = shapely.wkt.loads(layer.wkt).bounds
    assert (ymax - ymin) > 2.5 * (xmax - xmin)  # B's x is the robot's -y: long along R's y


def test_path_is_the_arc_ahead_or_the_line_to_the_goal() -> None:
    straight = shapely.wkt.loads(path_layer(Drive(0.1, 0.0, "cruise"), None, 0.048)[0].wkt)
    assert straight.length == pytest.approx(0.3, rel=1e-6)  # 0.1 m/s for 3 s
    arc = shapely.wkt.loads(path_layer(Drive(0.1, 0.5, "cruise"), None, 0.048)[0].wkt)
    assert arc.coords[-1][1] > 0.05  # turning left: ends on the robot's left
    assert path_layer(Drive(0.0, 0.0, "stopped"), None, 0.048) == []
    assert path_layer(Drive(0.0, 1.0, "turn"), None, 0.048) == []
    _line, goal = path_layer(Drive(0.1, 0.0, "goto"), (0.5, -0.2), 0.048)
    assert shapely.wkt.loads(goal.wkt).coords[0] == pytest.approx((0.5, -0.2))


def test_neighbours_are_relative_to_the_robot() -> None:
    me = Pose2(1.0, 0.0, math.pi / 2)
    [point] = neighbours_layer(me, {"r2": Pose2(1.0, 0.5, 0.0)})
    x, y = shapely.wkt.loads(point.wkt).coords[0]
    assert (x, y) == pytest.approx((0.5, 0.0)) and point.label == "r2"  # straight ahead
