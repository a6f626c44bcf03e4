"""robot.localizer on a fake clock and rendered frames: fixes fused and published at the frame's
time, freshness and staleness by the clock, goals in B from every frame, bad announcements refused."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from robot.config import RobotConfig
from robot.localizer import Localizer
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.camera_feed import Frame
from swarm.core.errors import CommandRefused, ConfigError
from swarm.core.geometry import Pose2
from swarm.core.messages import Beacon, Command
from swarm.core.testing import FakeClock
from swarm.sim.render import CeilingRenderer

BEACON_IN_WORLD = Pose2(1.5, 1.5, 0.5236)
HERE, FAR = Pose2(1.7, 1.2, 2.0), Pose2(2.9, 2.9, 0.0)  # FAR: the beacon out of view


@pytest.fixture(scope="module")
def frames() -> dict[str, npt.NDArray[np.uint8]]:
    renderer = ceiling(BeaconGeometry(), BEACON_IN_WORLD, seed=3)
    return {"here": renderer.render(HERE), "far": renderer.render(FAR)}


def ceiling(geometry: BeaconGeometry, beacon_in_world: Pose2, *, seed: int,
            extent: tuple[float, float, float, float] = (0, 0, 3, 3)) -> CeilingRenderer:
    """The reference camera's view of a ceiling 2.70 m up with this beacon on it."""
    return CeilingRenderer(camera=UpwardCamera(CameraInfo.reference()), ceiling_height=2.70, geometry=geometry,
                           beacon_in_world=beacon_in_world, extent=extent, seed=seed)


def localizer() -> tuple[Localizer, FakeClock]:
    clock = FakeClock()
    return Localizer(config=RobotConfig(id="r1"), upward=UpwardCamera(CameraInfo.reference()), clock=clock.ns), clock


def test_a_fix_is_published_at_its_frame_and_goes_stale_by_the_clock(frames: dict[str, npt.NDArray[np.uint8]]) -> None:
    loc, clock = localizer()
    assert loc.lost() and loc.fix_age() is None
    fixed = loc.locate(Frame(frames["here"], clock.ns(), 1))
    assert fixed is not None and fixed.fix and fixed.t == clock.ns() and fixed.seq == 1
    truth = BEACON_IN_WORLD.inverse().compose(HERE)
    assert math.hypot(fixed.x - truth.x, fixed.y - truth.y) < 0.005
    max_age = loc.loc.max_fix_age
    clock.advance(0.8 * max_age)
    predicted = loc.locate(Frame(frames["far"], clock.ns(), 2))
    assert predicted is not None and not predicted.fix and predicted.age == pytest.approx(0.8 * max_age)
    assert predicted.q < fixed.q and loc.last_reason.startswith("no beacon")
    assert not loc.lost() and loc.fix_age() == pytest.approx(0.8 * max_age)
    clock.advance(0.4 * max_age)
    assert loc.lost()
    assert loc.locate(Frame(frames["far"], clock.ns(), 3)) is None  # never a stale pose
    assert loc.counters == {"frames": 3, "fixes": 1, "no_beacon": 2, "stale_not_published": 1}
    assert loc.last_fix() is not None and loc.last_fix()["age"] == pytest.approx(1.2 * max_age)  # type: ignore[index]


def test_goals_in_the_beacon_frame_from_every_frame(frames: dict[str, npt.NDArray[np.uint8]]) -> None:
    loc, clock = localizer()
    t = clock.ns()
    assert loc.goal_in_beacon(Command(t=t, kind="waypoint", x=0.3, y=0.1, frame="beacon")) == (0.3, 0.1)
    with pytest.raises(CommandRefused, match="not localized"):
        loc.goal_in_beacon(Command(t=t, kind="waypoint", x=0.3, y=0.1, frame="robot"))
    with pytest.raises(CommandRefused, match="no navigator announced"):
        loc.goal_in_beacon(Command(t=t, kind="waypoint", x=1.5, y=1.5, frame="global"))
    assert loc.locate(Frame(frames["here"], t, 1)) is not None
    here = loc.estimate()
    assert here is not None
    gx, gy = loc.goal_in_beacon(Command(t=t, kind="waypoint", x=0.2, y=0.0, frame="robot"))
    assert (gx, gy) == pytest.approx(tuple(here.apply((0.2, 0.0))))
    b = BEACON_IN_WORLD
    assert loc.apply_beacon(Beacon(t=t, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[b.x, b.y, b.theta])) is False
    assert loc.goal_in_beacon(Command(t=t, kind="waypoint", x=1.5, y=1.5, frame="global")) == pytest.approx(
        (0.0, 0.0), abs=1e-9)


def test_an_announcement_that_cannot_be_used_keeps_the_old_beacon() -> None:
    loc, clock = localizer()
    with pytest.raises((ConfigError, ValueError)):
        loc.apply_beacon(Beacon(t=clock.ns(), ceiling=2.7, a=0.26, b=0.30, r=0.04, pose=[1.5, 1.5, 0.5]))
    assert loc.geometry == BeaconGeometry() and loc.ceiling == 2.70 and loc.beacon_in_global is None
    assert loc.apply_beacon(Beacon(t=clock.ns(), ceiling=2.5, a=0.45, b=0.3, r=0.04, pose=[1.5, 1.5, 0.5])) is True
    assert loc.beacon_in_global == Pose2(1.5, 1.5, 0.5)
    loc.locate(Frame(np.zeros((480, 640), np.uint8), clock.ns(), 1))
    assert loc.ceiling == 2.5  # from the announced epoch's frames on


MOVED = Pose2(1.8, 1.35, 0.9)  # where the navigator projects the beacon after a relocation


def announce(t: int, pose: Pose2, epoch: int, since: int | None, until: int | None = None) -> Beacon:
    return Beacon(t=t, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[pose.x, pose.y, pose.theta], epoch=epoch,
                  since=since, until=until, navigator="n1")


def test_a_relocated_beacon_carries_the_pose_into_its_new_epoch(frames: dict[str, npt.NDArray[np.uint8]]) -> None:
    """A standing robot across a relocation: fixes of epoch 0, no fix while the beacon is dark (the
    frame is not even looked at), then the filter carried into epoch 1's frame, where the first
    fix agrees with it; every pose names the epoch of its frame B."""
    renderer = ceiling(BeaconGeometry(), MOVED, seed=4)
    moved_frame = renderer.render(HERE)
    loc, clock = localizer()
    t0 = clock.ns()
    loc.apply_beacon(announce(t0, BEACON_IN_WORLD, 0, t0 - 10**9))
    first = loc.locate(Frame(frames["here"], clock.ns(), 1))
    assert first is not None and first.fix and first.epoch == 0
    loc.apply_beacon(announce(clock.ns(), BEACON_IN_WORLD, 0, t0 - 10**9, until=t0 + 5 * 10**8))  # notice
    clock.advance(0.6)  # dark now: the frame still shows the old beacon (a late projector), and is not used
    dark = loc.locate(Frame(frames["here"], clock.ns(), 2))
    assert dark is not None and not dark.fix and dark.epoch == 0 and "dark" in loc.last_reason
    assert loc.counters["beacon_dark"] == 1 and loc.counters["fixes"] == 1
    loc.apply_beacon(announce(clock.ns(), MOVED, 1, t0 + 8 * 10**8))
    clock.advance(0.3)
    after = loc.locate(Frame(moved_frame, clock.ns(), 3))
    assert after is not None and after.fix and after.epoch == 1 and loc.counters["epochs_entered"] == 1
    in_global = MOVED.compose(Pose2(after.x, after.y, after.theta))
    assert math.hypot(in_global.x - HERE.x, in_global.y - HERE.y) < 0.005
    assert loc.beacon_in_global == MOVED


def test_an_epoch_whose_predecessor_is_unknown_starts_again_from_a_fix(
        frames: dict[str, npt.NDArray[np.uint8]]) -> None:
    """Without both epochs' poses in G the filter cannot be carried: it restarts, never mixing frames."""
    renderer = ceiling(BeaconGeometry(), MOVED, seed=4)
    loc, clock = localizer()
    assert loc.locate(Frame(frames["here"], clock.ns(), 1)) is not None  # no announcement yet: epoch 0
    loc.apply_beacon(announce(clock.ns(), MOVED, 2, clock.ns() - 1))
    after = loc.locate(Frame(renderer.render(HERE), clock.ns(), 2))
    assert after is not None and after.fix and after.epoch == 2 and loc.counters["epochs_restarted"] == 1
    in_global = MOVED.compose(Pose2(after.x, after.y, after.theta))
    assert math.hypot(in_global.x - HERE.x, in_global.y - HERE.y) < 0.005


def test_a_frame_is_located_with_its_own_epochs_geometry(frames: dict[str, npt.NDArray[np.uint8]]) -> None:
    """A change of size announced ahead (epoch 1 from a later time, with a dark gap while the
    projector switches): a frame captured before the change is located with the old geometry even
    when it is processed after the announcement; one of the gap is not located; one of epoch 1 with
    the new geometry."""
    small = BeaconGeometry(0.30, 0.20, 0.027)
    renderer = ceiling(small, BEACON_IN_WORLD, seed=5)
    loc, clock = localizer()
    t0 = clock.ns()
    b = BEACON_IN_WORLD
    loc.apply_beacon(announce(t0, b, 0, t0 - 10**9, until=t0 + 2 * 10**8))
    assert loc.apply_beacon(Beacon(t=t0, ceiling=2.7, a=small.a, b=small.b, r=small.r, pose=[b.x, b.y, b.theta],
                                   epoch=1, since=t0 + 3 * 10**8, navigator="n1")) is True
    old = loc.locate(Frame(frames["here"], t0 + 10**8, 1))  # before the switch, processed after the news
    assert old is not None and old.fix and old.epoch == 0 and loc.geometry == BeaconGeometry()
    gap = loc.locate(Frame(frames["here"], t0 + 25 * 10**7, 2))
    assert gap is not None and not gap.fix and "dark" in loc.last_reason
    new = loc.locate(Frame(renderer.render(HERE), t0 + 4 * 10**8, 3))
    assert new is not None and new.fix and new.epoch == 1 and loc.geometry == small
    truth = BEACON_IN_WORLD.inverse().compose(HERE)
    assert math.hypot(new.x - truth.x, new.y - truth.y) < 0.01


SECOND = Pose2(2.6, 1.6, -0.4)  # a second navigator's beacon, of another shape
NARROW = BeaconGeometry(0.45, 0.20, 0.04)


def test_a_robot_hands_over_to_a_second_beacon_without_a_jump(frames: dict[str, npt.NDArray[np.uint8]]) -> None:
    """Filter in b1; a frame where only b2 (another shape) verifies: the filter is carried into b2's
    frame through both beacons' poses in G, the fix agrees with it, and the pose names b2."""
    there = Pose2(2.3, 1.4, 1.0)  # under b2, b1 out of view
    renderer = ceiling(NARROW, SECOND, seed=6, extent=(0, 0, 4, 3))
    loc, clock = localizer()
    t = clock.ns()
    loc.apply_beacon(announce(t, BEACON_IN_WORLD, 0, None), "b1")
    loc.apply_beacon(Beacon(t=t, ceiling=2.7, a=NARROW.a, b=NARROW.b, r=NARROW.r,
                            pose=[SECOND.x, SECOND.y, SECOND.theta], navigator="n2"), "b2")
    first = loc.locate(Frame(frames["here"], t, 1))
    assert first is not None and first.fix and first.beacon == "b1"
    assert loc.locate(Frame(renderer.render(HERE), t + 1, 2)) is not None  # b2 out of view from HERE: still b1
    assert loc.beacon_id == "b1"
    # the robot drove from HERE to ``there`` (no odometry in this test: the filter is put there)
    loc.filter.reset(BEACON_IN_WORLD.inverse().compose(there), np.diag([1e-4, 1e-4, 1e-3]))
    clock.advance(0.1)
    after = loc.locate(Frame(renderer.render(there), clock.ns(), 3))
    assert after is not None and after.fix and after.beacon == "b2" and loc.counters["handovers"] == 1
    in_global = SECOND.compose(Pose2(after.x, after.y, after.theta))
    assert math.hypot(in_global.x - there.x, in_global.y - there.y) < 0.005
    assert loc.counters["fixes_refused"] == 0  # the carried filter agreed with b2's first fix
    assert len(loc.frame_changes) == 1 and loc.frame_changes[0] is not None


def test_no_handover_during_its_own_beacons_short_switch_of_size() -> None:
    """While its beacon switches images (the next epoch announced, not begun), a robot that sees
    another beacon waits for its own rather than handing over (it would hand back a moment later)."""
    there = Pose2(2.3, 1.4, 1.0)
    renderer = ceiling(NARROW, SECOND, seed=6, extent=(0, 0, 4, 3))
    loc, clock = localizer()
    t = clock.ns()
    b = BEACON_IN_WORLD
    loc.apply_beacon(announce(t, b, 0, None, until=t + 10**8), "b1")
    loc.apply_beacon(Beacon(t=t, ceiling=2.7, a=0.30, b=0.20, r=0.027, pose=[b.x, b.y, b.theta], epoch=1,
                            since=t + 2 * 10**8), "b1")
    loc.apply_beacon(Beacon(t=t, ceiling=2.7, a=NARROW.a, b=NARROW.b, r=NARROW.r,
                            pose=[SECOND.x, SECOND.y, SECOND.theta]), "b2")
    gap = loc.locate(Frame(renderer.render(there), t + 15 * 10**7, 1))  # b2 in view, b1 between its epochs
    assert gap is None and loc.beacon_id == "b1" and loc.counters["handovers"] == 0
    later = loc.locate(Frame(renderer.render(there), t + 3 * 10**8, 2))  # b1's epoch 1 begun, not in view: b2
    assert later is not None and later.beacon == "b2" and loc.counters["handovers"] == 1


def test_in_view_of_two_beacons_a_robot_hands_over_once_nearer_the_other_by_the_margin() -> None:
    """Both beacons in view: near the middle of the overlap it keeps its own (it still verifies); past
    the middle by more than ``handover_margin`` it takes the other, whose fixes are the better ones."""
    b1, b2 = Pose2(1.5, 1.5, 0.0), Pose2(2.7, 1.5, 0.3)
    renderer = ceiling(BeaconGeometry(), b1, seed=8, extent=(0, 0, 4, 3))
    renderer.set_beacon(NARROW, b2, name="b2")
    loc, clock = localizer()
    t = clock.ns()
    loc.apply_beacon(announce(t, b1, 0, None), "b1")
    loc.apply_beacon(Beacon(t=t, ceiling=2.7, a=NARROW.a, b=NARROW.b, r=NARROW.r, pose=[b2.x, b2.y, b2.theta],
                            navigator="n2"), "b2")
    seq = 0

    def at(x: float) -> tuple[str, float]:
        nonlocal seq
        seq += 1
        here = Pose2(x, 1.5, 0.2)
        frame_b = b1 if loc.beacon_id == "b1" else b2  # the filter put at the truth (no odometry here)
        loc.filter.reset(frame_b.inverse().compose(here), np.diag([1e-4, 1e-4, 1e-3]))
        clock.advance(0.1)
        out = loc.locate(Frame(renderer.render(here), clock.ns(), seq))
        assert out is not None and out.fix
        frame = b1 if out.beacon == "b1" else b2
        g = frame.compose(Pose2(out.x, out.y, out.theta))
        return out.beacon, math.hypot(g.x - here.x, g.y - here.y)

    assert at(1.6)[0] == "b1"
    assert at(2.2)[0] == "b1"  # 0.7 from b1, 0.5 from b2: nearer b2, but not by the 0.3 m margin
    beacon, error = at(2.45)  # 0.95 from b1, 0.25 from b2: b2
    assert beacon == "b2" and loc.counters["handovers"] == 1 and error < 0.005
    assert at(1.95)[0] == "b2"  # back past the middle, within the margin: it keeps b2
    assert at(1.7)[0] == "b1" and loc.counters["handovers"] == 2
