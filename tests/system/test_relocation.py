"""System test: `swarm up --navigator-plan` with a mobile navigator that relocates its beacon once.

Two robots stand still near the beacon. The navigator serves there, announces the end of its epoch,
goes dark, drives 0.3 m in the sim, settles, and projects again. Each robot's served global pose
must be continuous across the move (the robot did not move; only the beacon did), agree with the
simulator's truth in the new epoch, and no fix may come from a frame captured while it was dark.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from swarm.core.keys import Keys
from swarm.core.messages import Beacon, PoseGlobal
from swarm.core.sim_messages import Truth
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_json, open_client, wait_until

pytestmark = pytest.mark.system
KEYS = Keys()
ROBOTS = ("r1", "r2")
PLAN = """\
plan:
  - [1.5, 1.5, 0.5236, 30.0]   # where it starts: 30 s there (the robots localize meanwhile, even on a busy machine)
  - [1.8, 1.4, 0.5236, 600.0]  # then 0.3 m away, for good
notice: 0.5
settle: 1.0
"""


def test_a_standing_robots_global_pose_holds_across_a_relocation(tmp_path: Path) -> None:
    plan = tmp_path / "plan.yaml"
    plan.write_text(PLAN)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = SwarmProcess(["up", "--listen", endpoint, "--log-dir", str(tmp_path / "logs"), "--robots", "2",
                         "--no-observer", "--http", "off", "--navigator-plan", str(plan),
                         "--robot-arg", "behaviour=idle"], tmp_path / "up.log")
    session = open_client(endpoint)
    try:
        with SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal) as poses, \
                SampleRecorder(session, KEYS.pattern("sim_truth"), Truth) as truth, \
                SampleRecorder(session, KEYS.pattern("beacon"), Beacon) as beacons:

            def refixed() -> bool:
                got = {p.id for p in poses.snapshot() if p.value.epoch == 1 and p.value.fix}
                return got >= set(ROBOTS)

            wait_until(refixed, 90.0, "both robots fixed in the beacon's second epoch")
            ended = [b.value for b in beacons.snapshot() if b.value.epoch == 0 and b.value.until is not None]
            started = [b.value for b in beacons.snapshot() if b.value.epoch == 1]
            assert ended and started
            until, since = ended[-1].until, started[-1].since
            assert until is not None and since is not None and since > until
            for rid in ROBOTS:
                mine = [p.value for p in poses.snapshot() if p.id == rid]
                before = [p for p in mine if p.epoch == 0 and p.fix]
                after = [p for p in mine if p.epoch == 1 and p.fix]
                assert before, f"{rid}: no fix before the relocation"
                assert all(p.t < until for p in before), f"{rid}: a fix from a frame of the dark"
                assert all(p.t >= since for p in after), f"{rid}: an epoch-1 fix from before its projection"
                jump = math.hypot(after[0].x - before[-1].x, after[0].y - before[-1].y)
                assert jump <= 0.01, f"{rid}: served pose jumped {jump * 1e3:.1f} mm across the relocation"
                samples = [s.value for s in truth.snapshot() if s.id == rid]
                nearest = min(samples, key=lambda s: abs(s.t - after[0].t))  # it stands: the nearest will do
                error = math.hypot(after[0].x - nearest.x, after[0].y - nearest.y)
                assert error <= 0.01, f"{rid}: {error * 1e3:.1f} mm from the sim's truth in the new epoch"
                print(f"{rid}: jump {jump * 1e3:.1f} mm, error in epoch 1 {error * 1e3:.1f} mm")
            status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
            assert status and status[0]["counters"]["relocations"] == 1 and status[0]["beacon"]["epoch"] == 1
            navigator = [s.value for s in truth.snapshot() if s.id == "n1"][-1]
            pose = started[-1].pose
            assert math.hypot(pose[0] - navigator.x, pose[1] - navigator.y) <= 0.01  # its own pose error
    finally:
        session.close()
        proc.stop()
        print(proc.output()[-4000:])
        for log in sorted((tmp_path / "logs").glob("navigator*.log")):
            print(f"===== {log.name}\n{log.read_text()[-3000:]}")
