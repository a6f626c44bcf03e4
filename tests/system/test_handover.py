"""System test: two navigators, each with its own beacon (of another shape), and a robot sent from one
beacon's area into the other's: it hands over with no jump in its served global pose, every fix is
attributed to the beacon it saw, and a query on `state` (answered by both navigators) lists it once."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.messages import PoseGlobal
from swarm.core.sim_messages import Truth
from swarm.core.testing import (
    SampleRecorder,
    SwarmProcess,
    free_port,
    get_json,
    open_client,
    swarm_cli,
    truth_at,
    wait_until,
)

pytestmark = pytest.mark.system
KEYS = Keys()
B1, B2 = (1.3, 1.5, 0.0), (2.9, 1.5, 0.3)  # 1.6 m apart: their areas overlap by about 0.4 m


def test_a_robot_driven_across_the_overlap_hands_over_without_a_jump(tmp_path: Path) -> None:
    plans = []
    for name, (x, y, phi) in (("n1", B1), ("n2", B2)):
        plan = tmp_path / f"{name}.yaml"
        plan.write_text(f"plan:\n  - [{x}, {y}, {phi}, 600]\n")
        plans += ["--navigator-plan", str(plan)]
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = SwarmProcess(["up", "--listen", endpoint, "--log-dir", str(tmp_path / "logs"), "--robots", "1",
                         "--no-observer", "--http", "off", *plans, "--robot-arg", "behaviour=idle",
                         "--sim-arg", "arena=[0,0,4.5,3]"], tmp_path / "up.log")
    session = open_client(endpoint)
    try:
        with SampleRecorder(session, KEYS.robot_pose_global("r1"), PoseGlobal) as poses, \
                SampleRecorder(session, KEYS.sim_truth("r1"), Truth) as truth:
            wait_until(lambda: any(p.value.fix and p.value.beacon == "b1" for p in poses.snapshot()), 60.0,
                       "r1 localized under b1")
            sent = swarm_cli("send", "r1", "waypoint", "3.2", "1.5", "--frame", "global", "--connect", endpoint)
            assert sent.returncode == 0, sent.stderr
            wait_until(lambda: sum(p.value.fix and p.value.beacon == "b2" for p in poses.snapshot()) >= 10, 90.0,
                       "r1 fixed under b2")
            served = [p.value for p in poses.snapshot() if p.value.fix]
            samples = sorted((s.value for s in truth.snapshot()), key=lambda s: s.t)
            switch = next(i for i, p in enumerate(served) if p.beacon == "b2")
            assert all(p.beacon == "b1" for p in served[:switch]) and all(p.beacon == "b2" for p in served[switch:])
            assert served[switch].navigator == "n2" and served[switch - 1].navigator == "n1"

            def at(t: int) -> Pose2:
                pose = truth_at(samples, t)
                assert pose is not None, "a served pose outside the recorded truth"
                return pose

            errors = [math.hypot(p.x - at(p.t).x, p.y - at(p.t).y) for p in served]
            assert max(errors) <= 0.01, f"a served pose {max(errors) * 1e3:.1f} mm from the sim's truth"
            a, b = served[switch - 1], served[switch]
            moved = math.hypot(at(b.t).x - at(a.t).x, at(b.t).y - at(a.t).y)
            jump = abs(math.hypot(b.x - a.x, b.y - a.y) - moved)
            assert jump <= 0.01, f"the served pose jumped {jump * 1e3:.1f} mm at the handover"
            print(f"handover: jump {jump * 1e3:.2f} mm, largest error {max(errors) * 1e3:.2f} mm")

        def answers() -> list[dict]:
            """Every navigator's answer (zenoh's default asks only the nearest: each is complete)."""
            return get_json(session, f"{KEYS.state()}?format=json", every=True)

        def under() -> list[tuple[str, str | None]]:
            return sorted((a["navigator"], a["robots"]["r1"]["navigator"]) for a in answers() if "r1" in a["robots"])

        # each navigator's answer is the whole swarm: r1 once, under n2, whichever answer a consumer gets
        assert wait_until(lambda: under() == [("n1", "n2"), ("n2", "n2")], 5.0, "r1 under n2 in both answers")
        assert [a["robots"]["r1"]["navigator"] for a in get_json(session, f"{KEYS.state()}?format=json")] == ["n2"]
    finally:
        session.close()
        proc.stop()
        print(proc.output()[-3000:])
