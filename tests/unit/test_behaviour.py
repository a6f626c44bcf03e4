"""robot.behaviour: Wander and go_to, closed loop through the limits and exact arc kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.behaviour import Drive, GoToParams, Wander, WanderParams, go_to
from swarm.core.geometry import Pose2, angle_diff
from swarm.core.kinematics import DriveLimits, integrate_arc, wheel_speeds

LIMITS = DriveLimits()
DT = 0.2


def advance(pose: Pose2, drive: Drive, dt: float = DT) -> Pose2:
    """What the robot daemon and the simulator do with a Drive: clamp, wheel speeds, exact arc."""
    v, w = LIMITS.clamp(drive.v, drive.w)
    left, right = wheel_speeds(v, w, LIMITS.wheel_base)
    return integrate_arc(pose, left * dt, right * dt, LIMITS.wheel_base)


@pytest.mark.parametrize("seed", range(4))
def test_wander_stays_within_radius(seed: int) -> None:
    params = WanderParams()
    wander = Wander(params, seed)
    rng = np.random.default_rng(seed)
    bearing = rng.uniform(-math.pi, math.pi)
    pose = Pose2(0.5 * math.cos(bearing), 0.5 * math.sin(bearing), rng.uniform(-math.pi, math.pi))
    states: set[str] = set()
    farthest = 0.0
    travelled = 0.0
    for k in range(round(300 / DT)):
        drive = wander.step(pose, k * DT)
        states.add(drive.state)
        new = advance(pose, drive)
        travelled += math.hypot(new.x - pose.x, new.y - pose.y)
        pose = new
        farthest = max(farthest, math.hypot(pose.x, pose.y))
    assert farthest <= params.radius + 0.35
    assert farthest > params.radius  # it did reach the edge, so the return rule was exercised
    assert states == {"cruise", "return"}
    assert travelled > 10.0  # it wandered: 300 s at up to 0.08 m/s


def test_wander_is_reproducible_per_seed() -> None:
    def path(seed: int) -> list[tuple[float, float]]:
        wander, pose, out = Wander(WanderParams(), seed), Pose2(0.5, 0.0, 0.0), []
        for k in range(200):
            pose = advance(pose, wander.step(pose, k * DT))
            out.append((pose.x, pose.y))
        return out

    assert path(3) == path(3)
    assert path(3) != path(4)


def test_wander_without_pose_searches() -> None:
    drive = Wander(WanderParams(), 0).step(None, 0.0)
    assert drive.state == "search"
    assert drive.v > 0 and drive.w != 0


def test_wander_heads_back_when_outside() -> None:
    wander = Wander(WanderParams(radius=0.8), 0)
    # outside, facing away from the origin: turn (in place) rather than drive further out
    drive = wander.step(Pose2(1.0, 0.0, 0.0), 0.0)
    assert drive.state == "return"
    assert drive.v == pytest.approx(0.0)
    assert abs(drive.w) > 1.0
    # outside, facing the origin: drive straight at it
    drive = wander.step(Pose2(1.0, 0.0, math.pi), 0.2)
    assert drive.state == "return"
    assert drive.v == pytest.approx(WanderParams().cruise)
    assert drive.w == pytest.approx(0.0)
    # stays in return until well inside (hysteresis at 0.7 radius)
    assert wander.step(Pose2(0.7, 0.0, math.pi), 0.4).state == "return"
    assert wander.step(Pose2(0.5, 0.0, math.pi), 0.6).state == "cruise"


@pytest.mark.parametrize("seed", range(6))
def test_go_to_converges_closed_loop(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = GoToParams()
    pose = Pose2(float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-math.pi, math.pi)))
    goal = (float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.8, 0.8)))
    start_distance = math.hypot(goal[0] - pose.x, goal[1] - pose.y)
    elapsed = 0.0
    for _ in range(round(120 / DT)):
        drive = go_to(pose, goal, params)
        if drive.state == "arrived":
            break
        elapsed += DT
        assert drive.state == "goto"
        assert drive.v >= 0.0  # never backs away
        pose = advance(pose, drive)
    else:
        pytest.fail(f"did not arrive within 120 s: at {pose}, goal {goal}")
    assert math.hypot(goal[0] - pose.x, goal[1] - pose.y) < params.tolerance
    assert (drive.v, drive.w) == (0.0, 0.0)
    # and not by a long detour: the time it took is of the order of the straight-line time
    assert elapsed < 3 * start_distance / params.speed + 10.0


def test_go_to_turns_towards_goal() -> None:
    params = GoToParams()
    left = go_to(Pose2(0.0, 0.0, 0.0), (0.0, 1.0), params)
    assert left.w > 0
    assert left.v == pytest.approx(0.0, abs=1e-12)  # goal at 90 deg: turn first
    right = go_to(Pose2(0.0, 0.0, 0.0), (1.0, -0.1), params)
    assert right.w < 0 and right.v > 0
    behind = go_to(Pose2(0.0, 0.0, 0.0), (-1.0, 0.0), params)
    assert behind.v == 0.0 and abs(behind.w) == pytest.approx(params.heading_gain * math.pi)
    near = go_to(Pose2(0.0, 0.0, 0.0), (0.03, 0.0), params)
    assert near.v == pytest.approx(1.5 * 0.03)  # slows down near the goal


def test_tour_visits_its_stops_in_turn_aligned_and_dwells() -> None:
    from robot.behaviour import Tour, TourParams

    stops = ((0.6, -0.4, 1.2), (0.0, 0.0, -2.0))
    tour = Tour(TourParams(stops=stops, dwell=2.0), GoToParams())
    pose, now, reached = Pose2(0.0, 0.0, 0.0), 0.0, []
    for _ in range(2000):
        drive = tour.step(pose, now)
        if drive.state.startswith("at stop") and (not reached or reached[-1][0] != drive.state):
            reached.append((drive.state, pose))
        pose = advance(pose, drive)
        now += DT
        if len(reached) == 3:
            break
    assert [s for s, _ in reached] == ["at stop 1", "at stop 2", "at stop 1"]  # and round again
    for (_, p), (x, y, theta) in zip(reached, (*stops, stops[0])):
        assert math.hypot(p.x - x, p.y - y) < 0.03 and abs(angle_diff(p.theta, theta)) < 0.02
    assert Tour(TourParams(), GoToParams()).step(pose, 0.0).state == "idle"
