"""The navigator's pure pieces: the projected beacon's epochs across a change (navigator.projected_beacon)
and the intake of poses into the swarm's table (navigator.pose_intake), on fake clocks."""

from __future__ import annotations

import dataclasses
import logging
import math

import pytest

from navigator.config import NavigatorConfig
from navigator.pose_conversion import rotate_covariance
from navigator.pose_intake import PoseIntake
from navigator.projected_beacon import ProjectedBeacon
from navigator.projector import Shown
from navigator.swarm_state import SwarmStateTable
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon, PoseGlobal, TaskReport
from swarm.core.runtime import BadInput
from swarm.core.schema import decode, encode

NOW = 1_700_000_000_000_000_000
LOG = logging.getLogger("test")


class Recorder:
    """A projector that remembers what it was asked to show."""

    def __init__(self) -> None:
        self.shown: list[Shown] = []

    def show(self, shown: Shown) -> None:
        self.shown.append(shown)

    def refresh(self, now: float) -> None:
        pass

    def close(self) -> None:
        pass


def beacon(**projector: float) -> tuple[ProjectedBeacon, Recorder]:
    config = NavigatorConfig()
    config = dataclasses.replace(config, projector=dataclasses.replace(config.projector, **projector))
    rec = Recorder()
    return ProjectedBeacon(config, rec, Pose2(1.0, 2.0, math.pi / 2), since=None), rec


def test_a_change_ends_the_epoch_after_the_notice_and_begins_the_next_after_the_latency() -> None:
    b, rec = beacon(notice=0.5, latency=0.1)
    g, brightness, scale, colour = b.requested({"scale": 0.5})
    assert colour == (1.0, 1.0, 1.0)  # white unless asked
    ending, following = b.reshape(g, brightness, scale, NOW, now=10.0)
    assert (ending.number, ending.until) == (0, NOW + 500_000_000)
    assert (following.number, following.since) == (1, NOW + 600_000_000)
    assert following.geometry == g and math.isclose(g.a, b.base.a * 0.5)
    assert b.changing and b.geometry == b.base  # still the old one shown until the switch
    b.switch_if_due(10.49)
    assert rec.shown == [] and b.changing
    b.switch_if_due(10.5)
    assert rec.shown == [Shown(True, g, brightness)] and not b.changing and b.geometry == g
    assert b.message(NOW, ending).until == ending.until and b.message(NOW).epoch == 1


def test_a_change_of_colour_is_shown_at_the_switch() -> None:
    b, rec = beacon(notice=0.5)
    g, brightness, scale, colour = b.requested({"green": 0.5, "blue": 0.0})
    assert colour == (1.0, 0.5, 0.0) and g == b.geometry
    b.reshape(g, brightness, scale, NOW, now=0.0, colour=colour)
    b.switch_if_due(0.5)
    assert rec.shown == [Shown(True, g, brightness, (1.0, 0.5, 0.0))] and b.colour == (1.0, 0.5, 0.0)


@pytest.mark.parametrize("values", [{"brightness": 1.5}, {"scale": -1.0}, {"r": 0.0}, {"red": 1.2}])
def test_an_impossible_change_says_why(values: dict[str, float]) -> None:
    b, _ = beacon()
    with pytest.raises(ConfigError):
        b.requested(values)


def test_a_relocation_ends_the_epoch_and_begins_the_next_where_it_stands() -> None:
    b, _ = beacon()
    assert b.end_at(NOW + 5).until == NOW + 5
    e = b.begin(Pose2(3.0, 0.0, 0.0), since=NOW + 9)
    assert (e.number, e.since, e.beacon_in_global) == (1, NOW + 9, Pose2(3.0, 0.0, 0.0))
    assert b.epochs.get(0) is not None and b.epochs.get(0).until == NOW + 5  # type: ignore[union-attr]


def intake() -> tuple[PoseIntake, BadInput]:
    config = NavigatorConfig()
    b, _ = beacon()
    bad = BadInput(LOG)
    table = SwarmStateTable(stale_after=config.stale_after, expire_after=config.expire_after,
                            max_robots=config.max_robots)
    return PoseIntake(config=config, keys=Keys(), beacon=b, table=table, bad=bad, log=LOG, clock=lambda: NOW), bad


def pose(**kw: object) -> bytes:
    fields = {"t": NOW - 10**7, "beacon": NavigatorConfig().beacon_id, "x": 0.5, "y": 0.0, "theta": 0.0, "q": 0.9,
              "seq": 1, **kw}
    return encode(PoseBeacon(**fields))  # type: ignore[arg-type]


KEY = "swarm/robot/r1/pose/beacon"


def test_a_pose_in_b_is_served_in_g_once_and_not_again() -> None:
    i, bad = intake()
    out = i.pose(KEY, pose())
    assert out is not None
    rid, wire = out
    g = decode(PoseGlobal, wire, "swarm/robot/r1/pose/global")
    assert rid == "r1" and g.navigator == i.config.id and g.beacon == NavigatorConfig().beacon_id
    assert (g.x, g.y, g.theta) == pytest.approx((1.0, 2.5, math.pi / 2))  # B at (1, 2) turned a quarter
    assert i.pose(KEY, pose()) is None and i.ignored == 1  # not newer than the entry
    assert i.converted == 1 and bad.total == 0


def test_bad_far_future_and_unknown_epoch_poses_are_counted_and_change_nothing() -> None:
    i, bad = intake()
    assert i.pose(KEY, b"\x93\x01") is None
    assert i.pose(KEY, pose(t=NOW + 10 * 10**9)) is None
    assert bad.total == 2
    assert i.pose(KEY, pose(epoch=7)) is None and i.ignored_epoch == 1
    assert i.table.snapshot(NOW, navigator="n1", beacon="b1", dropped={}).robots == {}


def test_a_pose_under_another_beacon_hands_the_robot_over() -> None:
    i, _ = intake()
    assert i.pose(KEY, pose()) is not None
    assert i.pose(KEY, pose(beacon="b2", seq=2, t=NOW)) is None
    assert i.table.handed_over == 1


def test_the_served_count_is_the_served_robots_own_count() -> None:
    i, _ = intake()
    assert i.served_count() == len(i.served()) == 0
    for rid in ("r1", "r2", "r3"):
        i.alive(f"swarm/alive/robot/{rid}", True)
        assert i.pose(f"swarm/robot/{rid}/pose/beacon", pose()) is not None
    i.alive("swarm/alive/robot/r3", False)  # its token gone: not served
    i.pose("swarm/robot/r2/pose/beacon", pose(beacon="b2", seq=2, t=NOW))  # handed over
    assert i.served_count() == len(i.served()) == 1


def task(state: str, t: int) -> bytes:
    return encode(TaskReport(t=t, task="waypoint", state=state))  # type: ignore[arg-type]


def test_tasks_are_done_when_every_served_robot_reported_done_since_the_stop_began() -> None:
    i, bad = intake()
    assert not i.tasks_done(NOW - 10**9)  # no robot served: nothing to wait for is not "done"
    for rid in ("r1", "r2"):
        i.alive(f"swarm/alive/robot/{rid}", True)
        assert i.pose(f"swarm/robot/{rid}/pose/beacon", pose()) is not None
    i.task("swarm/robot/r1/task", task("done", NOW - 10**8))
    assert not i.tasks_done(NOW - 10**9)  # r2 has not reported
    i.task("swarm/robot/r2/task", task("working", NOW - 10**8))
    assert not i.tasks_done(NOW - 10**9)
    i.task("swarm/robot/r2/task", task("done", NOW - 5 * 10**7))
    assert i.tasks_done(NOW - 10**9)
    assert not i.tasks_done(NOW - 6 * 10**7)  # r1's report came before this stop began
    i.task("swarm/robot/r2/task", task("working", NOW - 10**9))  # older than the newest: kept out
    assert i.tasks["r2"].state == "done"
    i.task("swarm/robot/r2/task", b"\x01")
    assert bad.total == 1


def test_the_effective_area_holds_the_beacons_surroundings_not_a_point_two_metres_out() -> None:
    b, _ = beacon()  # B at (1, 2), turned a quarter
    upward = UpwardCamera(CameraInfo.reference())
    assert b.inside([(1.0, 2.0), (1.0, 2.3), (3.5, 2.0), (1.0, -0.5)], upward) == [True, True, False, False]
    assert b.inside([], upward) == []


def test_a_batch_is_each_pose_in_turn_and_its_wire_is_the_messages() -> None:
    """PoseIntake.poses converts a batch at once; each pose in G must be what one PoseGlobal
    encodes to (field for field, same order), and the batch what the poses one by one give."""
    i, bad = intake()
    cov = [1e-4, 2e-5, 0.0, 2e-5, 3e-4, 1e-6, 0.0, 1e-6, 5e-4]
    batch = [(f"swarm/robot/r{n % 3}/pose/beacon", pose(seq=n + 1, t=NOW - 10**7 + n, x=0.1 * n, y=-0.2, theta=0.3,
                                                       cov=cov if n % 2 else None, age=0.05, fix=bool(n % 3)))
             for n in range(9)]
    batch.insert(4, (KEY, b"not msgpack"))
    batch.insert(6, ("swarm/robot/r1/pose/beacon", pose(seq=0, t=NOW - 10**8)))  # older than r1's entry: ignored
    out = i.poses(batch)
    assert [rid for rid, _ in out] == [f"r{n % 3}" for n in range(9)] and bad.total == 1 and i.ignored == 1
    b = i.beacon.projected(i.beacon.latest)
    for (rid, wire), n in zip(out, range(9)):
        m = decode(PoseBeacon, pose(seq=n + 1, t=NOW - 10**7 + n, x=0.1 * n, y=-0.2, theta=0.3,
                                    cov=cov if n % 2 else None, age=0.05, fix=bool(n % 3)), KEY)
        g = decode(PoseGlobal, wire, f"swarm/robot/{rid}/pose/global")
        expected = b.compose(Pose2(m.x, m.y, m.theta))
        assert (g.x, g.y, g.theta) == pytest.approx((expected.x, expected.y, expected.theta), abs=1e-12)
        assert wire == encode(PoseGlobal(t=g.t, x=g.x, y=g.y, theta=g.theta, beacon=g.beacon, navigator=g.navigator,
                                         seq=g.seq, cov=g.cov, fix=g.fix, age=g.age, epoch=g.epoch))
        assert (g.t, g.seq, g.fix, g.age) == (m.t, m.seq, m.fix, m.age)
        if m.cov is not None:
            assert g.cov == pytest.approx(rotate_covariance(m.cov, b.theta), abs=1e-15)
