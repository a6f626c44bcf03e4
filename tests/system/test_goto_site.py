"""System test: `swarm up` with one robot standing at site s1, sent to s8, three edges away on the demo
map's ring (s1 -> s5 -> s2 -> s8). It drives the edges on odometry, recognises each site, homes at
each, and must end within 2 cm and 2 deg of s8's learned pose by the simulator's truth, its
published pose in G (robot/r1/pose/site) agreeing with that truth."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from swarm.core.keys import Keys
from swarm.core.sim_messages import Truth
from swarm.core.site_messages import PoseSite
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, open_client, swarm_cli, wait_until
from swarm.sim.ceilings import SPOTS

pytestmark = pytest.mark.system
KEYS = Keys()


def test_a_robot_sent_three_edges_away_arrives_and_homes(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    start = SPOTS["s1"]
    proc = SwarmProcess(["up", "--listen", endpoint, "--log-dir", str(tmp_path / "logs"), "--robots", "1",
                         "--no-observer", "--http", "off", "--explorer", "none", "--robot-arg", "behaviour=idle",
                         "--sim-arg", f"robot_starts=[[{start.x},{start.y},{start.theta}]]"], tmp_path / "up.log")
    session = open_client(endpoint)
    try:
        with SampleRecorder(session, KEYS.pattern("robot_pose_site"), PoseSite) as homings, \
                SampleRecorder(session, KEYS.pattern("sim_truth"), Truth) as truth:

            def sent() -> bool:  # refused until the robot has its sites map and a frame
                r = swarm_cli("send", "r1", "goto-site", "s8", "--connect", endpoint, "--ack-timeout", "3")
                return r.returncode == 0

            wait_until(sent, 60.0, "r1 accepting goto-site s8", interval=1.0)

            def at_goal() -> bool:
                return any(h.value.site == "s8" for h in homings.snapshot())

            wait_until(at_goal, 150.0, "r1 homed at s8")
            sites = [h.value.site for h in homings.snapshot()]
            assert sites == ["s1", "s5", "s2", "s8"], sites
            final = [h.value for h in homings.snapshot() if h.value.site == "s8"][-1]
            here = [t.value for t in truth.snapshot() if t.id == "r1"][-1]  # it stands still at the goal now
            goal = SPOTS["s8"]
            assert math.hypot(here.x - goal.x, here.y - goal.y) < 0.02
            assert abs(math.degrees(math.remainder(here.theta - goal.theta, 2 * math.pi))) < 2.0
            assert math.hypot(final.x - here.x, final.y - here.y) < 0.02  # its pose in G, from the site's
            assert abs(math.degrees(math.remainder(final.theta - here.theta, 2 * math.pi))) < 2.0
    finally:
        session.close()
        proc.stop()
