"""robot.site_route: a goto-site over the demo map's edges, closed over the sim's renders (a robot whose
odometry is 2 % off), and its failures: a wrong turn replanned, an unsure arrival, no view in time, an
edge the robot cannot drive. Seeded; the demo map learned once into a temporary folder."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from robot.site_route import RouteParams, SiteRoute
from robot.sites import store
from robot.sites.model import Edge, SitesMap
from robot.sites.recognition import Params, Recognition, Recognizer
from swarm.core.errors import SitesError
from swarm.core.geometry import Pose2
from swarm.sim.ceilings import SPOTS, SiteViews, default_site_views
from swarm.sim.demo_sites import learn_demo_sites
from swarm.sim.site_drive import drive_route


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> tuple[SitesMap, SiteViews, Recognizer]:
    folder = tmp_path_factory.mktemp("demo")
    learn_demo_sites(folder / "map", 0, cache=folder / "cache")
    m = store.load(folder / "map")
    return m, default_site_views(0), Recognizer(m, Params())


def test_a_robot_drives_four_edges_one_of_them_backing_up_and_homes_at_the_goal(
        world: tuple[SitesMap, SiteViews, Recognizer]) -> None:
    m, views, rec = world
    run = drive_route(m, views, rec, SPOTS, "s3", "s2", start_offset=Pose2(0.02, -0.015, math.radians(1.5)),
                      slip=0.02)  # s3 s7 s1 s5 s2: s7 -> s1 is almost behind s7's heading
    route, true = run.route, run.true
    assert route.phase == "done", run.log
    assert [site for site, _, _ in run.homings] == ["s3", "s7", "s1", "s5", "s2"]
    assert all(err_m < 0.02 and err_deg < 2.0 for _, err_m, err_deg in run.homings)
    err = SPOTS["s2"].inverse().compose(true)
    assert math.hypot(err.x, err.y) < 0.005 and abs(math.degrees(err.theta)) < 0.6
    assert route.homed is not None and route.homed.in_global is not None
    g = route.homed.in_global
    assert math.hypot(g.x - true.x, g.y - true.y) < 0.005  # its pose in G from the site's


def recognition(site: str | None, scores: dict[str, float | None], reason: str = "") -> Recognition:
    return Recognition(site, scores, reason)


def test_a_wrong_turn_is_replanned_from_where_the_robot_is(world: tuple[SitesMap, SiteViews, Recognizer]) -> None:
    m = world[0]
    route = SiteRoute(m, "s1", "s8", 0.0)
    assert [e.dst for e in route.route] == ["s5", "s2", "s8"]
    route.on_view(recognition("s7", {"s7": 0.9}), None, Pose2(0, 0, 0), 1.0)  # it stands at s7, not s1
    assert route.site == "s7" and route.phase == "measure"
    assert [e.dst for e in route.route] == ["s1", "s5", "s2", "s8"]
    assert any("not s1" in line for line in route.log)


def test_an_arrival_it_is_not_sure_of_stops_the_route_and_says_why(
        world: tuple[SitesMap, SiteViews, Recognizer]) -> None:
    route = SiteRoute(world[0], "s1", "s5", 0.0, RouteParams(view_retries=2))
    for i in range(3):
        assert route.wants_view(1.0 + i) is not None
        route.on_view(recognition(None, {"s1": None}, "all NIL"), None, Pose2(0, 0, 0), 1.0 + i)
    assert route.phase == "failed" and "not sure it is at s1" in route.why
    assert route.drive(Pose2(0, 0, 0), 4.0) == (0.0, 0.0)


def test_no_view_in_time_fails_the_route(world: tuple[SitesMap, SiteViews, Recognizer]) -> None:
    route = SiteRoute(world[0], "s1", "s5", 0.0, RouteParams(settle_s=0.4, view_timeout_s=5.0))
    assert route.drive(Pose2(0, 0, 0), 5.0) == (0.0, 0.0) and route.phase == "measure"
    assert route.drive(Pose2(0, 0, 0), 5.5) == (0.0, 0.0) and route.phase == "failed"
    assert "no view" in route.why


def test_an_edge_it_cannot_drive_is_refused_before_it_starts(world: tuple[SitesMap, SiteViews, Recognizer]) -> None:
    m = world[0].without_edge("s1", "s5").with_edge(
        Edge("s1", "s5", "follow-wall", (("distance_m", 1.1), ("offset_m", 0.3), ("side", 1.0)), 1.1))
    with pytest.raises(SitesError, match="drives only go-towards"):
        SiteRoute(m, "s1", "s2", 0.0)
    with pytest.raises(SitesError, match="no route"):
        SiteRoute(SitesMap(m.width, m.height, m.sites), "s1", "s2", 0.0)


def test_the_learned_map_file_has_the_sites_poses(world: tuple[SitesMap, SiteViews, Recognizer],
                                                 tmp_path: Path) -> None:
    m = world[0]
    assert m.sites["s8"].pose == pytest.approx((SPOTS["s8"].x, SPOTS["s8"].y, SPOTS["s8"].theta))
    store.save(tmp_path, m)
    assert store.load(tmp_path).sites["s8"].pose == m.sites["s8"].pose
