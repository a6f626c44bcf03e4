"""swarm.sim.world: simulated robots, the motor watchdog, walls and encoders."""

from __future__ import annotations

import math

import pytest

from swarm.core.geometry import Pose2, angle_diff
from swarm.sim.world import Arena, World

L = 0.048
DT = 0.1


START = Pose2(1.0, 1.0, 0.0)


def make_world(pose: Pose2 = START, **kw: float) -> World:
    return World(arena=Arena(), robots={"r1": pose}, wheel_base=L, **kw)


def run(world: World, start: float, steps: int, command: tuple[float, float] | None = None) -> float:
    """Step the world ``steps`` times by DT from ``start``, commanding each step if asked; return the end time."""
    now = start
    for _ in range(steps):
        if command is not None:
            world.command("r1", *command, now)
        now = round(now + DT, 9)
        world.step(now, DT)
    return now


def test_command_unknown_robot() -> None:
    assert not make_world().command("nobody", 0.1, 0.1, 0.0)


def test_straight_drive_with_repeated_commands() -> None:
    w = make_world()
    run(w, 0.0, 20, command=(0.1, 0.1))
    r = w.robots["r1"]
    assert r.pose.x == pytest.approx(1.2)
    assert r.pose.y == pytest.approx(1.0)
    assert (r.enc_left, r.enc_right) == pytest.approx((0.2, 0.2))


def test_motor_watchdog_stops_wheels_after_timeout() -> None:
    w = make_world(motor_timeout=0.5)
    assert w.command("r1", 0.1, 0.1, 0.0)
    run(w, 0.0, 20)  # no further commands, 2 s
    r = w.robots["r1"]
    # moved only while now - command_time <= 0.5 s: 5 steps of 0.1 s
    assert r.pose.x == pytest.approx(1.0 + 0.05)
    assert (r.left, r.right) == (0.0, 0.0)
    assert r.enc_left == pytest.approx(0.05)
    # a new command starts it again
    run(w, 2.0, 3, command=(0.1, 0.1))
    assert w.robots["r1"].pose.x == pytest.approx(1.08)


def test_wheel_speeds_clamped_to_motor_limit() -> None:
    w = make_world(max_wheel_speed=0.25)
    w.command("r1", 1.0, -1.0, 0.0)
    r = w.robots["r1"]
    assert (r.left, r.right) == (0.25, -0.25)


def test_rotation_in_place() -> None:
    w = make_world()
    run(w, 0.0, 3, command=(-0.012, 0.012))
    r = w.robots["r1"]
    assert (r.pose.x, r.pose.y) == pytest.approx((1.0, 1.0))
    assert abs(angle_diff(r.pose.theta, 3 * 0.024 * DT / L)) < 1e-9


@pytest.mark.parametrize(
    ("pose", "axis", "limit"),
    [
        (Pose2(2.9, 1.5, 0.0), "x", 3.0 - 0.03),
        (Pose2(0.1, 1.5, math.pi), "x", 0.03),
        (Pose2(1.5, 2.9, math.pi / 2), "y", 3.0 - 0.03),
        (Pose2(1.5, 0.1, -math.pi / 2), "y", 0.03),
    ],
)
def test_walls_clamp_the_pose_and_encoders_slip(pose: Pose2, axis: str, limit: float) -> None:
    w = make_world(pose, robot_radius=0.03)
    run(w, 0.0, 20, command=(0.2, 0.2))  # 0.4 m towards the wall, 0.1 m away
    r = w.robots["r1"]
    assert getattr(r.pose, axis) == pytest.approx(limit)
    other = "y" if axis == "x" else "x"
    assert getattr(r.pose, other) == pytest.approx(getattr(pose, other))
    assert (r.enc_left, r.enc_right) == pytest.approx((0.4, 0.4))  # the wheels kept turning
    assert Arena().contains(r.pose.x, r.pose.y, margin=0.03 - 1e-12)


def test_encoders_accumulate_signed_travel() -> None:
    w = make_world(Pose2(1.5, 1.5, 0.0))
    t = run(w, 0.0, 10, command=(0.1, 0.05))
    t = run(w, t, 10, command=(-0.05, 0.02))
    r = w.robots["r1"]
    assert r.enc_left == pytest.approx(10 * DT * 0.1 + 10 * DT * -0.05)
    assert r.enc_right == pytest.approx(10 * DT * 0.05 + 10 * DT * 0.02)


def test_several_robots_move_independently() -> None:
    w = World(arena=Arena(), robots={"a": Pose2(1.0, 1.0, 0.0), "b": Pose2(2.0, 2.0, 0.0)}, wheel_base=L)
    w.command("a", 0.1, 0.1, 0.0)
    w.step(0.1, 0.1)
    assert w.robots["a"].pose.x == pytest.approx(1.01)
    assert w.robots["b"].pose == Pose2(2.0, 2.0, 0.0)


def test_a_body_with_a_wheel_radius_error_counts_more_than_it_rolls() -> None:
    world = World(arena=Arena(0, 0, 10, 10), robots={})
    world.add_body("n1", Pose2(5.0, 5.0, 0.0), wheel_base=0.1, enc_scale=(1.01, 0.99))
    body = world.robots["n1"]
    world.command("n1", 0.2, 0.2, 0.0)
    for i in range(5):  # 0.5 s: within the motor controller's watchdog
        world.step(0.1 * (i + 1), 0.1)
    assert body.pose.x == pytest.approx(5.1) and body.pose.theta == pytest.approx(0.0)  # it went straight
    assert (body.enc_left, body.enc_right) == pytest.approx((0.101, 0.099))  # its encoders say it turned
