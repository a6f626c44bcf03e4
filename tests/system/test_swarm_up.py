"""System tests: the real `swarm up` (router, sim, navigator, 4 robots, each its own process).

One `swarm up` serves these tests (and test_swarm_record's: tests/system/conftest.py), in any
order: each test starts once every robot is localized, and gives back the robots it commanded; the
SIGTERM test stops it, and a test that comes after that gets a new one.
"""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import zenoh

from swarm.cli.inspect_ls import alive
from swarm.core.geometry import Pose2, angle_diff
from swarm.core.messages import PoseGlobal, Track
from swarm.core.sim_messages import Truth
from swarm.core.site_messages import SiteRecognition
from swarm.core.testing import (
    ROOT,
    SampleRecorder,
    SwarmProcess,
    children_of,
    cmdline,
    get_json,
    page_get,
    pid_alive,
    swarm_cli,
    truth_at,
    wait_until,
)
from tests.system.swarm_up_rig import KEYS, ROBOTS, state

pytestmark = pytest.mark.system


def test_state_lists_every_robot(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    _, _, session = swarm
    entry = state(session)["robots"]["r1"]
    assert entry["alive"] is True
    assert 0.0 <= entry["age"] < 1.0  # served with its age, and fresh


class TruthTable(SampleRecorder[Truth]):
    """Every robot's sim truth by time, recorded as it comes; ``at`` interpolates between samples."""

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session, KEYS.pattern("sim_truth"), Truth, keys=KEYS)

    def at(self, robot: str, t: int) -> Pose2 | None:
        return truth_at(sorted(self.values(robot), key=lambda m: m.t), t)


def test_global_poses_match_sim_truth(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    _, _, session = swarm
    truth = TruthTable(session)
    with truth, SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal) as poses:
        wait_until(lambda: poses.ids() == set(ROBOTS) and len(poses) >= 120, 30.0, "120 global poses")
    checked = 0
    for rec in poses.snapshot():
        robot, pose = rec.id, rec.value
        true = truth.at(robot, pose.t)
        if true is None:
            continue
        err = math.hypot(pose.x - true.x, pose.y - true.y)
        assert err < 0.05, f"{robot} at t={pose.t}: position error {err:.3f} m"
        assert abs(math.degrees(angle_diff(pose.theta, true.theta))) < 2.0, f"{robot}: heading error"
        checked += 1
    assert checked >= 100


def test_observer_identifies_and_tracks_every_robot(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """In the realistic world (LEDs on their own clocks, dropped frames, lens, JPEG, a glare, lamps, a
    foreign blinker): every robot named by its LED code within 5 s of the observer's first frame, its
    track within 2 cm of truth (p95), and hardly a track anywhere else (a line at a distractor or a swapped
    id would be far from its robot)."""
    _, _, session = swarm
    truth = TruthTable(session)
    # about 12 s of tracks (4 robots at 30 fps): long enough that one brief swap as two robots pass
    # is the rare event the bound below allows, not 5 % of a 3-second sample
    with truth, SampleRecorder(session, KEYS.pattern("observer_track", observer="o1"), Track) as tracks:
        wait_until(lambda: tracks.ids() == set(ROBOTS) and len(tracks) >= 1500, 60.0,
                   "tracks of every robot from the observer")
    status = wait_until(lambda: (get_json(session, "swarm/observer/o1/status?format=json") or [None])[0], 10.0,
                        "the observer's status")
    after = status["config"]["identified_after_s"]
    assert set(after) == set(ROBOTS) and max(after.values()) <= 5.0, after
    errors = []
    for rec in tracks.snapshot():
        true = truth.at(rec.id, rec.value.t)
        if true is not None:
            errors.append(math.hypot(rec.value.x - true.x, rec.value.y - true.y))
    assert len(errors) >= 1200
    errors.sort()
    assert errors[len(errors) // 2] < 0.01 and errors[int(0.95 * len(errors))] < 0.02  # median 1 cm, p95 2 cm
    # a track far from its robot is a wrong id (a swap, a light that is not the robot): rare and brief
    # (the realistic bench: under 0.1 % of lines); two robots passing are reported at their midpoint
    far = [e for e in errors if e > 0.05]
    assert len(far) <= 0.01 * len(errors), f"{len(far)} of {len(errors)} tracks over 5 cm from their robot: {far}"


def test_observer_page_serves_live_video(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """The observer's page in `swarm up`: HTML, then a fresh augmented JPEG, and robots in its state."""
    up, _, _ = swarm
    base = f"http://{up.http}"  # type: ignore[attr-defined]

    token_file = up.token_file  # type: ignore[attr-defined]

    def fetch(path: str) -> bytes:
        return page_get(base + path, token_file)

    assert b"<html" in wait_until(lambda: fetch("/"), 20.0, "the observer's page").lower()
    # the demo's page commands robots, so it has a login on loopback too: nothing without the token
    assert page_get(base + "/state.json") == b"" and b"log in</title>" in page_get(base + "/")
    assert oct(token_file.stat().st_mode & 0o777) == "0o600"
    state = wait_until(lambda: (lambda d: d if len(d.get("robots", [])) == 4 else None)(
        json.loads(fetch("/state.json") or b"{}")), 20.0, "four robots on the page")
    assert {r["id"] for r in state["robots"]} == set(ROBOTS)
    jpeg = wait_until(lambda: fetch("/frame.jpg"), 10.0, "a frame")
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None and image.shape == (480, 640, 3)


def test_zenoh_cli_get_from_readme(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """The README's exact `zenoh ... get` line prints swarm/state as JSON (port swapped for the test's)."""
    _, endpoint, _ = swarm
    readme = (ROOT / "README.md").read_text()
    match = re.search(r"^\s*(zenoh --mode client .*get .*swarm/state\?format=json'?)\s*$", readme, re.M)
    assert match, "README must show the zenoh get line for swarm/state"
    argv = shlex.split(match.group(1).replace("tcp/127.0.0.1:7447", endpoint))
    zenoh_bin = Path(sys.executable).with_name("zenoh")
    result = subprocess.run([str(zenoh_bin), *argv[1:]], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout.strip().splitlines()[0])
    assert set(ROBOTS) <= set(doc["robots"])


def test_explorer_recognizes_sites_beyond_the_beacon(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """r2 tours sites s1 and s7, beyond the beacon's area: without a fix it publishes robot/r2/site
    and names the site it stands at, and never another one."""
    _, _, session = swarm
    with SampleRecorder(session, KEYS.robot_site("r2"), SiteRecognition) as sites:
        wait_until(lambda: any(m.site for m in sites.values()), 90.0, "r2 to recognize a site beyond the beacon")
    got = sites.values()
    assert {m.site for m in got} <= {None, "s1", "s7"} and all(m.lost for m in got)


def test_inspection_commands(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    _, endpoint, _ = swarm
    ls = swarm_cli("ls", "--connect", endpoint)
    assert ls.returncode == 0, ls.stderr
    listed = {tuple(line.split()) for line in ls.stdout.splitlines()}
    assert {("robot", r) for r in ROBOTS} | {("navigator", "n1"), ("sim", "sim"), ("router", "main"),
                                             ("observer", "o1")} <= listed
    status = swarm_cli("get", "swarm/robot/r2/status", "--connect", endpoint)
    assert status.returncode == 0, status.stderr
    assert '"id":"r2"' in status.stdout and '"fixes"' in status.stdout
    echo = swarm_cli("echo", "swarm/robot/r3/odom", "--count", "3", "--connect", endpoint)
    assert echo.returncode == 0, echo.stderr
    assert len(echo.stdout.splitlines()) == 3 and '"key":"swarm/robot/r3/odom"' in echo.stdout


def test_stop_command_halts_robot(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    _, endpoint, session = swarm
    log = TruthLog(session, "r1")
    try:
        sent = swarm_cli("send", "r1", "stop", "--connect", endpoint)
        assert sent.returncode == 0, sent.stderr
        sent_at = time.time_ns()

        def standing_still() -> bool:
            # truth over the last 0.5 s of sim time, all of it after the stop was sent, does not move
            recent = log.since(sent_at + 1)
            if not recent or (recent[-1][0] - recent[0][0]) < 0.5e9:
                return False
            window = [p for t, p in recent if t >= recent[-1][0] - 0.5e9]
            first = window[0]
            return all(math.hypot(p.x - first.x, p.y - first.y) < 1e-6 and abs(p.theta - first.theta) < 1e-6
                       for p in window)

        wait_until(standing_still, 5.0, "r1's sim truth to stop moving after `swarm send r1 stop`")
    finally:
        resumed = swarm_cli("send", "r1", "resume", "--connect", endpoint)
        log.close()
    assert resumed.returncode == 0, resumed.stderr


def test_supervisor_restarts_a_killed_robot(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    up, _, session = swarm
    [victim] = [pid for pid in children_of(up.pid)
                if "--id\0r4\0" in Path(f"/proc/{pid}/cmdline").read_text()]
    os.kill(victim, signal.SIGKILL)
    wait_until(lambda: state(session)["robots"]["r4"]["lost"], 3.0, "r4 marked lost")

    def back() -> bool:
        r4 = state(session)["robots"]["r4"]
        return not r4["lost"] and r4["age"] is not None and r4["age"] < 0.5

    wait_until(back, 20.0, "r4 restarted by swarm up and localizing again")
    assert "robot r4 exited with code -9; restarting" in up.output()


class TruthLog(SampleRecorder[Truth]):
    """One robot's sim truth, recorded as it comes (t ns, pose)."""

    def __init__(self, session: zenoh.Session, robot: str) -> None:
        super().__init__(session, KEYS.sim_truth(robot), Truth, keys=KEYS)

    def since(self, t_ns: int) -> list[tuple[int, Pose2]]:
        return [(m.t, Pose2(m.x, m.y, m.theta)) for m in self.values() if m.t >= t_ns]

    def stopped_at(self, after_ns: int, still_for: float = 0.5) -> float | None:
        """Seconds from ``after_ns`` to when the robot stopped and stayed still ``still_for`` s; None if not."""
        seq = self.since(after_ns)
        for i, (t0, p0) in enumerate(seq):
            rest = [p for t, p in seq[i:] if t <= t0 + still_for * 1e9]
            if seq[-1][0] >= t0 + still_for * 1e9 and all(
                    math.hypot(p.x - p0.x, p.y - p0.y) < 1e-6 and abs(angle_diff(p.theta, p0.theta)) < 1e-6
                    for p in rest):
                return (t0 - after_ns) * 1e-9
        return None



def robot_status(session: zenoh.Session, robot: str) -> dict:
    replies = get_json(session, f"{KEYS.robot_status(robot)}?format=json")
    return replies[0] if replies else {}


def test_motors_stop_when_velocity_commands_stop(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """SIGKILL the process that commands a robot: its wheels stop within 0.5 s (sim truth)."""
    _, endpoint, session = swarm
    log = TruthLog(session, "r2")
    sender = subprocess.Popen([sys.executable, "-m", "swarm", "send", "r2", "velocity", "0.05", "0.3", "--for", "30",
                               "--connect", endpoint], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    try:
        wait_until(lambda: robot_status(session, "r2").get("mode") == "manual", 10.0, "r2 under velocity commands")
        killed = time.time_ns()
        sender.kill()
        wait_until(lambda: log.stopped_at(killed) is not None, 5.0, "r2's wheels to stop")
        stop = log.stopped_at(killed)
        assert stop is not None and stop < 0.5, f"stopped {stop} s after its commander died"
        print(f"r2 stopped {stop:.3f} s after the commanding process was killed")
    finally:
        swarm_cli("send", "r2", "resume", "--connect", endpoint)
        sender.kill()
        sender.wait()
        log.close()


def test_motors_stop_when_the_robot_daemon_is_killed(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """SIGKILL a moving robot's daemon: its motor controller's own heartbeat timeout stops the wheels."""
    up, _, session = swarm
    log = TruthLog(session, "r3")
    try:
        before = time.time_ns()
        wait_until(lambda: len(log.since(before)) > 10 and log.stopped_at(before, 0.2) is None, 10.0, "r3 moving")
        [victim] = [pid for pid in children_of(up.pid) if "--id\0r3\0" in Path(f"/proc/{pid}/cmdline").read_text()]
        killed = time.time_ns()
        os.kill(victim, signal.SIGKILL)
        wait_until(lambda: log.stopped_at(killed) is not None, 5.0, "r3's wheels to stop")
        stop = log.stopped_at(killed)
        assert stop is not None and stop < 0.5, f"stopped {stop} s after its daemon died"
        print(f"r3 stopped {stop:.3f} s after its daemon was killed")
    finally:
        log.close()


def test_square_trajectory_closes(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """The paper's square (0.5 m) driven on the fused pose closes within 5 cm of its start in sim truth."""
    _, endpoint, session = swarm
    log = TruthLog(session, "r4")
    try:
        sent = swarm_cli("send", "r4", "waypoint", "0.1", "0.0", "--frame", "beacon", "--connect", endpoint)
        assert sent.returncode == 0, sent.stderr
        wait_until(lambda: robot_status(session, "r4").get("mode") == "stopped", 30.0, "r4 at the beacon's origin")
        started = time.time_ns()
        sent = swarm_cli("send", "r4", "trajectory", "square", "--size", "0.5", "--connect", endpoint)
        assert sent.returncode == 0, sent.stderr
        wait_until(lambda: robot_status(session, "r4").get("mode") == "trajectory", 5.0, "r4 on its trajectory")
        wait_until(lambda: robot_status(session, "r4").get("mode") == "stopped", 60.0, "the square driven")
        path = log.since(started)
        start, end = path[0][1], path[-1][1]
        far = max(math.hypot(p.x - start.x, p.y - start.y) for _, p in path)
        closing = math.hypot(end.x - start.x, end.y - start.y)
        print(f"square 0.5 m: closes within {100 * closing:.2f} cm (farthest point {far:.3f} m)")
        assert far > 0.6  # the diagonal of the square was driven
        assert closing < 0.05
    finally:
        swarm_cli("send", "r4", "resume", "--connect", endpoint)
        log.close()


def test_sigterm_stops_everything_cleanly(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    up, _, session = swarm

    def daemons() -> list[int]:  # the supervised children, `python -m swarm ROLE` (not the sites map's learner)
        return [k for k in children_of(up.pid) if b"-m\x00swarm\x00" in cmdline(k)]

    wait_until(lambda: len(daemons()) == 8, 30.0, "router, sim, navigator, observer and 4 robots running")
    # and each of them up (its liveliness token declared: its SIGTERM handler is in place by then)
    wait_until(lambda: len(alive(session, KEYS, 1.0)) >= 7, 30.0, "every daemon alive on zenoh")
    kids = children_of(up.pid)
    start = time.monotonic()
    up.proc.send_signal(signal.SIGTERM)
    code = up.proc.wait(timeout=10)
    elapsed = time.monotonic() - start
    assert code == 0, up.output()[-3000:]
    assert elapsed < 5.0
    assert "not every daemon exited cleanly" not in up.output()
    # every child gone: the daemons before swarm up exits, multiprocessing's helper just after it
    wait_until(lambda: not [k for k in kids if pid_alive(k)], 5.0, "every child of swarm up gone")
