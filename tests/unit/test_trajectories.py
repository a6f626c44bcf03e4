"""robot.trajectories: the paper's straight, square and semicircle runs, closed-loop in a pure simulation.

Every control period (0.2 s) the runner gets a noisy pose estimate (5 mm, 0.5 deg: a beacon fix's
size of error) and its command is applied to a robot whose wheels are miscalibrated (left +3 %,
right -2 %), integrated with swarm.core.kinematics.integrate_arc. Seeded.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.trajectories import Arc, Line, TrajectoryParams, TrajectoryRunner, Turn, plan
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2, angle_diff
from swarm.core.kinematics import DriveLimits, integrate_arc, wheel_speeds

LIMITS = DriveLimits()  # 48 mm, 0.12 m/s, 86 deg/s
START = Pose2(0.3, -0.2, 0.7)


def run(path_shape: str, size: float, *, start: Pose2 = START, seed: int = 1, noise: bool = True,
        params: TrajectoryParams | None = None, direction: str = "left",
        bias: tuple[float, float] = (1.03, 0.98)) -> tuple[TrajectoryRunner, list[Pose2], list[tuple[float, float]]]:
    rng = np.random.default_rng(seed)
    path = plan(path_shape, size, start, direction=direction)  # type: ignore[arg-type]
    runner = TrajectoryRunner(path, limits=LIMITS, params=params)
    period = runner.params.period
    true = start
    poses = [true]
    commands = []
    t = 0.0
    while not runner.done and t < 300.0:
        est = true
        if noise:
            est = Pose2(true.x + rng.normal(0, 0.005), true.y + rng.normal(0, 0.005),
                        true.theta + rng.normal(0, math.radians(0.5)))
        drive = runner.step(est, t)
        commands.append((drive.v, drive.w))
        left, right = wheel_speeds(drive.v, drive.w, LIMITS.wheel_base)
        true = integrate_arc(true, left * bias[0] * period, right * bias[1] * period, LIMITS.wheel_base)
        poses.append(true)
        t += period
    assert runner.done, f"{path_shape} not finished after {t:.0f} s"
    return runner, poses, commands


def within_limits(commands: list[tuple[float, float]]) -> bool:
    return all(abs(v) <= LIMITS.v_max + 1e-12 and abs(w) <= LIMITS.w_max + 1e-12 for v, w in commands)


def test_plans() -> None:
    square = plan("square", 1.0, Pose2(0.0, 0.0, 0.0))
    lines = [s for s in square.segments if isinstance(s, Line)]
    assert np.allclose([s.end for s in lines], [(1, 0), (1, 1), (0, 1), (0, 0)], atol=1e-12)
    assert [s.heading for s in square.segments if isinstance(s, Turn)] == pytest.approx(
        [math.pi / 2, math.pi, -math.pi / 2, 0.0], abs=1e-12)
    assert square.length == pytest.approx(4.0)
    semi = plan("semicircle", 1.0, Pose2(0.0, 0.0, 0.0), frame="global")
    arc = semi.segments[0]
    assert isinstance(arc, Arc) and arc.center == pytest.approx((0.0, 0.5)) and arc.end == pytest.approx((0, 1))
    assert semi.frame == "global"
    right = plan("semicircle", 1.0, Pose2(0.0, 0.0, 0.0), direction="right").segments[0]
    assert isinstance(right, Arc) and right.end == pytest.approx((0, -1))
    straight = plan("straight", 2.0, Pose2(1.0, 1.0, math.pi / 2))
    assert np.allclose(straight.waypoints(0.5), [(1, 1), (1, 1.5), (1, 2), (1, 2.5), (1, 3)])


@pytest.mark.parametrize(("shape", "size", "needle"), [("circle", 1.0, "not one of"), ("square", 0.0, "size"),
                                                       ("square", math.nan, "size")])
def test_bad_plans(shape: str, size: float, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        plan(shape, size, START)


def test_bad_params() -> None:
    with pytest.raises(ConfigError, match="speed"):
        TrajectoryParams(speed=-0.1)


def test_square_closes_within_5_cm() -> None:
    runner, poses, commands = run("square", 1.0)
    end = poses[-1]
    closure = math.dist((end.x, end.y), (START.x, START.y))
    heading = math.degrees(angle_diff(end.theta, START.theta))
    print(f"\nsquare 1 m: closes within {closure * 100:.2f} cm, heading {heading:.2f} deg, {len(commands) * 0.2:.0f} s")
    assert closure < 0.05
    assert abs(angle_diff(end.theta, START.theta)) < math.radians(5)
    assert within_limits(commands)
    # every corner is visited: the path passes within 3 cm of each
    for corner in [seg.end for seg in runner.path.segments if isinstance(seg, Line)]:
        assert min(math.dist((p.x, p.y), corner) for p in poses) < 0.03
    # and never strays from the outline
    lines = [seg for seg in runner.path.segments if isinstance(seg, Line)]
    assert max(min(distance_to_segment(p, s) for s in lines) for p in poses) < 0.03


def test_square_to_the_right_and_without_noise_closes_tighter() -> None:
    _, poses, _ = run("square", 0.5, noise=False, direction="right")
    end = poses[-1]
    assert math.dist((end.x, end.y), (START.x, START.y)) < 0.015


def distance_to_segment(p: Pose2, seg: Line) -> float:
    a, b, q = np.array(seg.start), np.array(seg.end), np.array([p.x, p.y])
    t = float(np.clip(np.dot(q - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0))
    return float(np.linalg.norm(q - (a + t * (b - a))))


def test_straight_line() -> None:
    runner, poses, commands = run("straight", 1.5)
    line = runner.path.segments[0]
    assert isinstance(line, Line)
    assert math.dist((poses[-1].x, poses[-1].y), line.end) < 0.02
    assert max(distance_to_segment(p, line) for p in poses) < 0.02
    assert within_limits(commands)
    # cruising at the configured speed, as the paper's runs
    assert max(v for v, _ in commands) == pytest.approx(0.10)


def test_semicircle() -> None:
    runner, poses, commands = run("semicircle", 1.0)
    arc = runner.path.segments[0]
    assert isinstance(arc, Arc)
    radii = [math.dist((p.x, p.y), arc.center) for p in poses]
    assert max(abs(r - arc.radius) for r in radii) < 0.02
    assert math.dist((poses[-1].x, poses[-1].y), arc.end) < 0.02
    assert abs(angle_diff(poses[-1].theta, START.theta + math.pi)) < math.radians(5)
    assert within_limits(commands)


def test_limits_hold_when_the_params_ask_for_more() -> None:
    fast = TrajectoryParams(speed=0.5, turn_rate=math.radians(200))
    _, poses, commands = run("square", 0.6, params=fast)
    assert within_limits(commands)
    assert max(abs(w) for _, w in commands) == pytest.approx(LIMITS.w_max)
    assert math.dist((poses[-1].x, poses[-1].y), (START.x, START.y)) < 0.05


def test_no_pose_means_standing_still_and_done_means_zero() -> None:
    runner = TrajectoryRunner(plan("straight", 0.5, START), limits=LIMITS)
    drive = runner.step(None, 0.0)
    assert (drive.v, drive.w, drive.state) == (0.0, 0.0, "no pose")
    assert runner.step(START, 0.2).state == "straight"
    end = runner.path.segments[0]
    assert isinstance(end, Line)
    done = runner.step(Pose2(end.end[0], end.end[1], START.theta), 0.4)
    assert (done.v, done.w, done.state) == (0.0, 0.0, "done") and runner.done and runner.finished == 0.4


def test_a_robot_facing_away_turns_on_the_spot_first() -> None:
    runner = TrajectoryRunner(plan("straight", 1.0, Pose2(0, 0, 0)), limits=LIMITS)
    drive = runner.step(Pose2(0.0, 0.0, math.pi), 0.0)
    assert drive.v == 0.0 and abs(drive.w) > 0
