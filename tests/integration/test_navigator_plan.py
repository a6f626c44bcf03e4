"""Integration test: a mobile navigator in the simulator takes a plan given on navigator/{id}/plan by
`swarm plan` (a real router, sim and navigator process): it relocates its beacon to the plan's stop;
a bad plan gets an error reply and is counted, not taken; a file that is no plan is one clear line;
a navigator waiting for its robots' tasks moves on as soon as they report done; one with
leave_empty moves on once its robot is handed over to another navigator."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import msgpack
import zenoh

from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon, PoseGlobal, TaskReport
from swarm.core.schema import encode
from swarm.core.testing import SwarmProcess, free_port, get_json, open_client, swarm_cli, wait_until

KEYS = Keys()


def mobile_navigator(spawn: Callable[..., SwarmProcess], *overrides: str) -> tuple[str, zenoh.Session]:
    """A router, a sim with one robot and navigator n1's body, and n1 itself, mobile, with ``overrides``:
    the router's endpoint and a client session to it."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    spawn("sim", "--robots", "1", "--connect", endpoint, "overhead.enabled=false", "navigators=[n1]",
          "beacon.pose=[1.5,1.5,0.5236]")
    spawn("navigator", "--id", "n1", "--connect", endpoint, "motion.kind=sim", "projector.output=sim",
          "motion.notice=0.2", "motion.settle=0.5", *overrides)
    return endpoint, session


def test_a_plan_given_live_moves_the_beacon(spawn: Callable[..., SwarmProcess], tmp_path: Path) -> None:
    endpoint, session = mobile_navigator(spawn)

    def status() -> dict:
        replies = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
        return replies[0] if replies else {}

    try:
        wait_until(lambda: status().get("mode") == "serving", 20.0, "the mobile navigator serving")
        bad = [r.err.payload.to_string() for r in session.get(
            KEYS.navigator_plan("n1"), payload=msgpack.packb({"t": time.time_ns(), "stops": [[1.8, 1.5]]}),
            timeout=5.0) if r.err is not None]  # a stop without heading and dwell
        assert bad and "stops[0]" in bad[0] and status()["counters"]["bad_input"] == 1
        plan = tmp_path / "plan.yaml"
        plan.write_text("plan:\n  - [1.8, 1.4, 0.5236, 30]\n")
        sent = swarm_cli("plan", "n1", str(plan), "--connect", endpoint)
        assert sent.returncode == 0, sent.stderr
        assert json.loads(sent.stdout)["stops"] == 1
        moved = wait_until(lambda: (s := status()) and s["counters"]["relocations"] == 1 and s, 60.0,
                           "the beacon relocated to the plan's stop")
        x, y, phi = moved["beacon"]["pose"]
        assert moved["beacon"]["epoch"] == 1 and moved["counters"]["plans"] == 1
        assert math.hypot(x - 1.8, y - 1.4) < 0.03 and abs(phi - 0.5236) < math.radians(3)
    finally:
        session.close()


def test_a_file_that_is_no_plan_is_one_clear_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    for text, why in [("plan: [[1, 2]]\n", "list of [X, Y, PHI, DWELL]"), ("stops: []\n", "unknown key"),
                      ("plan: [[1, 2, 0, 5]]\nloop: maybe\n", "'loop' must be")]:
        bad.write_text(text)
        out = swarm_cli("plan", "n1", str(bad), "--connect", f"tcp/127.0.0.1:{free_port()}")
        assert out.returncode != 0 and why in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_a_navigator_waiting_for_tasks_moves_on_once_its_robot_reports_done(
        spawn: Callable[..., SwarmProcess]) -> None:
    """A stop's dwell of 60 s is only its time-out: the robot it serves (here the test's own session,
    publishing its pose and liveliness as a robot does) reports its task done, and the navigator
    announces its relocation at once."""
    _, session = mobile_navigator(spawn, "motion.wait_tasks=true",
                                  "motion.plan=[[1.5,1.5,0.5236,60],[1.8,1.4,0.5236,60]]")
    token = session.liveliness().declare_token(KEYS.alive("robot", "r1"))
    pose_pub = session.declare_publisher(KEYS.robot_pose_beacon("r1"))
    seq = [0]

    def status() -> dict:
        seq[0] += 1  # the stand-in robot's pose, as the real one publishes it at its camera's rate
        pose_pub.put(encode(PoseBeacon(t=time.time_ns(), beacon="b1", x=0.1, y=0.0, theta=0.0, q=0.9, seq=seq[0])))
        replies = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
        return replies[0] if replies else {}

    try:
        wait_until(lambda: status().get("mode") == "serving", 20.0, "the mobile navigator serving")
        wait_until(lambda: "r1" in get_json(session, f"{KEYS.state()}?format=json")[0]["robots"] and status(), 10.0,
                   "r1 served")
        assert status()["counters"]["moved_on_tasks"] == 0  # working, not done: it stays
        session.put(KEYS.robot_task("r1"), encode(TaskReport(t=time.time_ns(), task="waypoint", state="done")))
        moved = wait_until(lambda: (s := status()) and s["counters"]["moved_on_tasks"] == 1 and s, 10.0,
                           "the navigator moving on once r1's task is done (not after its 60 s dwell)")
        assert moved["mode"] in ("announced", "moving", "settling", "serving")
    finally:
        pose_pub.undeclare()
        token.undeclare()
        session.close()


def test_a_navigator_with_leave_empty_moves_on_once_its_robot_is_handed_over(
        spawn: Callable[..., SwarmProcess]) -> None:
    """The stand-in robot is served under b1; then another navigator (n2, the test's session) serves it
    in b2: n1 has served robots at this stop and serves none now, so after leave_empty (0.5 s), long
    before the stop's 60 s dwell, it announces its relocation."""
    _, session = mobile_navigator(spawn, "motion.leave_empty=0.5",
                                  "motion.plan=[[1.5,1.5,0.5236,60],[1.8,1.4,0.5236,60]]")
    token = session.liveliness().declare_token(KEYS.alive("robot", "r1"))
    pose_pub = session.declare_publisher(KEYS.robot_pose_beacon("r1"))
    seq, in_b2 = [0], [False]

    def status() -> dict:
        seq[0] += 1  # the stand-in robot's pose: under b1, then under b2 (with n2's pose in G, as n2 puts it)
        t, beacon = time.time_ns(), "b2" if in_b2[0] else "b1"
        pose_pub.put(encode(PoseBeacon(t=t, beacon=beacon, x=0.1, y=0.0, theta=0.0, q=0.9, seq=seq[0])))
        if in_b2[0]:
            session.put(KEYS.robot_pose_global("r1"), encode(PoseGlobal(t=t, x=2.6, y=1.5, theta=0.0, beacon="b2",
                                                                        navigator="n2", seq=seq[0])))
        replies = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
        return replies[0] if replies else {}

    try:
        wait_until(lambda: status().get("mode") == "serving", 20.0, "the mobile navigator serving")
        wait_until(lambda: (r := get_json(session, f"{KEYS.state()}?format=json")[0]["robots"].get("r1"))
                   and r["navigator"] == "n1" and status(), 10.0, "r1 served by n1")
        time.sleep(1.0)  # not synchronisation: r1 stays served this long, and n1 must stay with it
        assert status()["counters"]["moved_on_empty"] == 0 and status()["mode"] == "serving"
        in_b2[0] = True
        moved = wait_until(lambda: (s := status()) and s["counters"]["moved_on_empty"] == 1 and s, 10.0,
                           "n1 moving on once r1 is n2's (not after its 60 s dwell)")
        assert moved["counters"]["handed_over"] >= 1 and moved["counters"]["moved_on_tasks"] == 0
    finally:
        pose_pub.undeclare()
        token.undeclare()
        session.close()
