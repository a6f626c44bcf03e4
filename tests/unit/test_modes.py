"""robot.modes on a fake clock: command time-outs stop the motors (safety), modes change as commands
and localization say, and every change is told."""

from __future__ import annotations

import numpy as np
import pytest

from robot.behaviour import Drive, TourParams
from robot.config import RobotConfig
from robot.modes import ModeController
from robot.site_route import RouteParams, SiteRoute
from robot.sites.homing import Offset
from robot.sites.model import Edge, Reference, Site, SitesMap, Template
from robot.sites.recognition import Recognition
from swarm.core.errors import CommandRefused
from swarm.core.geometry import Pose2
from swarm.core.kinematics import DriveLimits
from swarm.core.testing import FakeClock

HERE = Pose2(0.1, -0.2, 0.3)


def controller(behaviour: str = "idle") -> tuple[ModeController, FakeClock, list[tuple[str, str]]]:
    config = RobotConfig(id="r1", behaviour=behaviour)
    d = config.drive
    clock, said = FakeClock(), []
    modes = ModeController(config=config, limits=DriveLimits(wheel_base=d.wheel_base, v_max=d.v_max, w_max=d.w_max),
                           monotonic=clock, say=lambda level, text: said.append((level, text)))
    return modes, clock, said


def test_a_velocity_command_holds_for_its_timeout_then_the_motors_stop() -> None:
    modes, clock, said = controller()
    timeout = modes.config.drive.cmd_timeout
    modes.velocity(0.05, 0.5)
    assert modes.control(HERE, 0.0) == Drive(0.05, 0.5, "manual")
    clock.advance(timeout - 0.01)
    assert not modes.manual_expired() and modes.control(HERE, 0.0).state == "manual"
    clock.advance(0.02)
    assert modes.manual_expired()  # the daemon controls at once, not at the next tick
    drive = modes.control(HERE, 0.0)
    assert (drive.v, drive.w) == (0.0, 0.0) and modes.mode == "stopped"
    assert ("info", "mode manual -> stopped (velocity commands stopped)") in said


def test_a_repeated_velocity_command_extends_the_hold() -> None:
    modes, clock, _ = controller()
    for _ in range(5):
        modes.velocity(0.05, 0.0)
        clock.advance(0.8 * modes.config.drive.cmd_timeout)
        assert modes.control(HERE, 0.0).state == "manual"


def test_velocity_is_clamped_keeping_the_turning_radius() -> None:
    modes, _, _ = controller()
    modes.velocity(0.5, 0.5)
    drive = modes.control(HERE, 0.0)
    assert drive.v == pytest.approx(0.12) and drive.w == pytest.approx(0.12)


def test_a_waypoint_stops_when_the_fix_is_too_old() -> None:
    modes, _, said = controller()
    modes.go_to((1.0, 0.0))
    max_age = modes.config.localization.max_fix_age
    assert modes.control(HERE, max_age - 0.1).state != "stopped"
    drive = modes.control(HERE, max_age + 0.1)
    assert (drive.v, drive.w) == (0.0, 0.0) and modes.mode == "stopped"
    assert said[-1] == ("info", f"mode waypoint -> stopped (localization lost (no fix for {max_age:.1f} s))")


def test_auto_holds_still_while_never_localized_then_stop_and_resume() -> None:
    modes, clock, said = controller("wander")
    clock.advance(modes.config.localization.lost_after + 0.1)
    assert modes.control(None, None) == Drive(0.0, 0.0, "lost")
    modes.stop()
    assert modes.mode == "stopped" and modes.control(HERE, 0.0) == Drive(0.0, 0.0, "stopped")
    modes.resume()
    assert modes.mode == "auto" and said[-1] == ("info", "mode stopped -> auto (resume command)")


def test_a_trajectory_is_refused_unless_localized_and_runs_from_here() -> None:
    modes, _, _ = controller()
    with pytest.raises(CommandRefused, match="not localized"):
        modes.follow("square", 0.5, "left", "beacon", None, None)
    with pytest.raises(CommandRefused, match="beacon's pose in G"):
        modes.follow("square", 0.5, "left", "global", HERE, None)
    modes.follow("square", 0.5, "left", "beacon", HERE, None)
    assert modes.mode == "trajectory" and modes.trajectory_start == HERE
    assert modes.control(HERE, 0.0).state != "stopped"


def test_cut_off_from_its_router_the_robot_holds_still_and_drives_on_when_it_is_back() -> None:
    modes, clock, said = controller("wander")
    limit = modes.config.drive.cut_off_after
    assert modes.control(HERE, 0.0).state not in ("cut off", "stopped")  # wandering, fixed
    clock.advance(0.1)
    assert modes.control(HERE, 0.0, connected=False).state != "cut off"  # a blip is not a cut
    clock.advance(limit + 0.01)
    assert modes.control(HERE, 0.0, connected=False) == Drive(0.0, 0.0, "cut off")
    clock.advance(30.0)
    assert modes.control(HERE, 0.0, connected=False) == Drive(0.0, 0.0, "cut off")
    assert modes.control(HERE, 0.0, connected=True).state != "cut off" and modes.mode == "auto"
    assert ("info", "the router is back") in said


def test_a_waypoint_stops_for_good_when_cut_off() -> None:
    modes, clock, said = controller()
    modes.go_to((1.0, 0.0))
    modes.control(HERE, 0.0, connected=False)
    clock.advance(modes.config.drive.cut_off_after + 0.1)
    drive = modes.control(HERE, 0.0, connected=False)
    assert (drive.v, drive.w) == (0.0, 0.0) and modes.mode == "stopped"
    assert modes.control(HERE, 0.0, connected=True) == Drive(0.0, 0.0, "stopped")  # no one asked it to go on
    assert said[-2][1].startswith("mode waypoint -> stopped (cut off from its router")


def test_a_waypoint_is_carried_into_a_new_beacon_frame_or_stopped() -> None:
    modes = ModeController(config=RobotConfig(id="r1"), limits=DriveLimits())
    modes.go_to((1.0, 0.0))
    modes.change_frame(Pose2(-1.0, 0.0, 0.0))  # B' is 1 m along B's x
    assert modes.mode == "waypoint" and modes.goal_in_beacon == (0.0, 0.0)
    modes.change_frame(None)  # the filter restarted: the goal cannot be carried
    assert modes.mode == "stopped"


def two_sites() -> SitesMap:
    image = np.zeros((24, 32), dtype=np.uint8)
    sites = {n: Site(n, (Reference(image=image, templates=(Template(0, 0, 8),)),)) for n in ("a", "b")}
    return SitesMap(32, 24, sites).with_edge(
        Edge("a", "b", "go-towards", (("distance_m", 1.0), ("heading_deg", 0.0)), 1.0))


def test_a_goto_site_drives_without_a_fix_and_stops_when_cut_off() -> None:
    modes, clock, said = controller()
    route = SiteRoute(two_sites(), "a", "b", clock(), RouteParams(settle_s=0.0))
    modes.go_to_site(route)
    assert modes.mode == "site"
    route.on_view(Recognition("a", {"a": 0.9, "b": None}), Offset(Pose2(0.0, 0.0, 0.0), 3, 0.0), Pose2(0, 0, 0),
                  clock())  # homed at a: the edge to b starts
    drive = modes.control(None, None, connected=True, odom=Pose2(0.0, 0.0, 0.0))  # no fix at all: it drives
    assert drive.v > 0 and modes.mode == "site"
    assert any("homed at a" in text for _, text in said)
    modes.control(None, None, connected=False, odom=Pose2(0.1, 0.0, 0.0))
    clock.advance(modes.config.drive.cut_off_after + 0.1)
    drive = modes.control(None, None, connected=False, odom=Pose2(0.1, 0.0, 0.0))
    assert (drive.v, drive.w) == (0.0, 0.0) and modes.mode == "stopped"


def test_a_goto_site_that_fails_stops_the_robot_and_says_why() -> None:
    modes, clock, said = controller()
    route = SiteRoute(two_sites(), "a", "b", clock(), RouteParams(settle_s=0.0, view_timeout_s=1.0))
    modes.go_to_site(route)
    clock.advance(1.5)  # no view came
    drive = modes.control(None, None, odom=Pose2(0.0, 0.0, 0.0))
    assert (drive.v, drive.w) == (0.0, 0.0) and modes.mode == "stopped"
    assert said[-1][1].startswith("mode site -> stopped (goto-site b: no view in time")


def test_a_waypoint_is_a_task_done_when_reached_failed_when_replaced_or_stopped() -> None:
    modes, _, _ = controller()
    modes.go_to((1.0, 0.0))
    assert modes.task_reports == [("waypoint", "working", "")]
    modes.go_to((0.5, 0.0))  # a new waypoint replaces the one under way
    assert modes.task_reports[1:] == [("waypoint", "failed", "replaced: waypoint (0.500, 0.000) in the beacon frame"),
                                      ("waypoint", "working", "")]
    modes.task_reports.clear()
    modes.control(Pose2(0.5, 0.0, 0.0), 0.0)  # there
    assert modes.mode == "stopped" and modes.task_reports == [("waypoint", "done", "")]
    modes.task_reports.clear()
    modes.go_to((1.0, 0.0))
    modes.stop()
    assert modes.task_reports == [("waypoint", "working", ""), ("waypoint", "failed", "stop command")]


def test_a_velocity_command_is_no_task_and_a_tour_round_is_one() -> None:
    modes, clock, _ = controller()
    modes.velocity(0.05, 0.0)
    modes.control(HERE, 0.0)
    assert modes.task_reports == []
    config = RobotConfig(id="r1", behaviour="tour", tour=TourParams(stops=((0.0, 0.0, 0.0), (0.2, 0.0, 0.0)),
                                                                     dwell=1.0))
    d = config.drive
    tour = ModeController(config=config, limits=DriveLimits(wheel_base=d.wheel_base, v_max=d.v_max, w_max=d.w_max),
                          monotonic=clock)
    for here in (Pose2(0.0, 0.0, 0.0), Pose2(0.2, 0.0, 0.0)):  # at each stop, aligned: it holds its dwell there
        tour.control(here, 0.0)
        clock.advance(1.1)
        tour.control(here, 0.0)
    assert tour.task_reports == [("tour", "done", "")]


def test_a_recall_drives_a_wanderer_back_towards_the_beacon_until_it_is_near_or_no_longer_named() -> None:
    modes, clock, said = controller("wander")
    far = Pose2(1.5, 0.0, 0.0)
    assert modes.recall()
    drive = modes.control(far, 0.0)
    assert drive.state == "recalled" and drive.w != 0.0  # turning to face B's origin, behind it
    assert any("recalled by the navigator" in text for _, text in said)
    clock.advance(3.1)  # no recall for longer than its hold: its own behaviour again
    assert modes.control(far, 0.0).state != "recalled"
    modes.recall()
    assert modes.control(Pose2(0.1, 0.0, 0.0), 0.0).state != "recalled"  # near B's origin: over
    tour, _, _ = controller("tour")
    assert not tour.recall()  # a tour goes where its stops are
    idle, _, _ = controller("idle")
    assert not idle.recall()  # an idle robot stands where it was put
    modes.go_to((2.0, 0.0))
    assert not modes.recall()  # a task under way is never overridden
