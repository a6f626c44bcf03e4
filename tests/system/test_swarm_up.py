"""System tests: the real `swarm up` (router, sim, navigator, 4 robots, each its own process).

One `swarm up` serves the module's tests in order; the last test stops it with SIGTERM.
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
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from swarm.geometry import Pose2, angle_diff, interpolate_pose
from swarm.keys import Keys
from swarm.messages import PoseGlobal, Track, Truth
from swarm.schema import decode
from tests.conftest import ROOT, SwarmProcess, free_port, get_json, open_client, swarm_cli, wait_until

pytestmark = pytest.mark.system
ROBOTS = ["r1", "r2", "r3", "r4"]
KEYS = Keys()


def children_of(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def pid_alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def swarm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[SwarmProcess, str, zenoh.Session]]:
    tmp = tmp_path_factory.mktemp("up")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = SwarmProcess(["up", "--listen", endpoint, "--log-dir", str(tmp / "logs")], tmp / "up.log")
    session = open_client(endpoint)
    try:
        yield up, endpoint, session
    finally:
        session.close()
        up.stop()
        print(f"===== swarm up\n{up.output()[-6000:]}")
        for log in sorted((tmp / "logs").glob("*.log")):
            print(f"===== {log.name}\n{log.read_text()[-2000:]}")


def state(session: zenoh.Session) -> dict:
    replies = get_json(session, f"{KEYS.state()}?format=json")
    return replies[0] if replies else {}


def test_state_lists_every_robot(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    _, _, session = swarm

    def all_fresh() -> bool:
        robots = state(session).get("robots", {})
        return all(r in robots and robots[r]["x"] is not None and not robots[r]["lost"] for r in ROBOTS)

    wait_until(all_fresh, 40.0, "swarm/state to list r1..r4 with poses")
    entry = state(session)["robots"]["r1"]
    assert entry["alive"] is True
    assert 0.0 <= entry["age"] < 1.0  # served with its age, and fresh


def test_global_poses_match_sim_truth(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    _, _, session = swarm
    truth: dict[str, dict[int, Pose2]] = {r: {} for r in ROBOTS}
    poses: list[tuple[str, PoseGlobal]] = []
    lock = threading.Lock()

    def on_truth(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        msg = decode(Truth, sample.payload.to_bytes(), key)
        with lock:
            truth[KEYS.parse(key).ids["robot"]][msg.t] = Pose2(msg.x, msg.y, msg.theta)

    def on_pose(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with lock:
            poses.append((KEYS.parse(key).ids["robot"], decode(PoseGlobal, sample.payload.to_bytes(), key)))

    subs = [session.declare_subscriber(KEYS.pattern("sim_truth"), on_truth),
            session.declare_subscriber(KEYS.pattern("robot_pose_global"), on_pose)]
    try:
        wait_until(lambda: len({r for r, _ in poses}) == 4 and len(poses) >= 120, 30.0, "120 global poses")
    finally:
        for s in subs:
            s.undeclare()
    checked = 0
    with lock:
        for robot, pose in poses:
            times = sorted(truth[robot])
            if pose.t in truth[robot]:
                true = truth[robot][pose.t]
            else:  # between two truth samples: interpolate
                after = [t for t in times if t > pose.t]
                before = [t for t in times if t < pose.t]
                if not after or not before:
                    continue
                t0, t1 = before[-1], after[0]
                true = interpolate_pose(truth[robot][t0], t0, truth[robot][t1], t1, pose.t)
            err = math.hypot(pose.x - true.x, pose.y - true.y)
            assert err < 0.05, f"{robot} at t={pose.t}: position error {err:.3f} m"
            assert abs(math.degrees(angle_diff(pose.theta, true.theta))) < 2.0, f"{robot}: heading error"
            checked += 1
    assert checked >= 100


def test_observer_identifies_and_tracks_every_robot(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    """The observer names every robot by its LED code alone and its world position matches truth."""
    _, _, session = swarm
    truth: dict[str, dict[int, Pose2]] = {r: {} for r in ROBOTS}
    tracks: list[tuple[str, Track]] = []
    lock = threading.Lock()

    def on_truth(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        msg = decode(Truth, sample.payload.to_bytes(), key)
        with lock:
            truth[KEYS.parse(key).ids["robot"]][msg.t] = Pose2(msg.x, msg.y, msg.theta)

    def on_track(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with lock:
            tracks.append((KEYS.parse(key).ids["robot"], decode(Track, sample.payload.to_bytes(), key)))

    subs = [session.declare_subscriber(KEYS.pattern("sim_truth"), on_truth),
            session.declare_subscriber(KEYS.pattern("observer_track", observer="o1"), on_track)]
    try:
        wait_until(lambda: {r for r, _ in tracks} == set(ROBOTS) and len(tracks) >= 200, 40.0,
                   "tracks of every robot from the observer")
    finally:
        for sub in subs:
            sub.undeclare()
    errors = []
    with lock:
        for robot, track in tracks:
            times = sorted(truth[robot])
            before = [t for t in times if t <= track.t]
            after = [t for t in times if t >= track.t]
            if not before or not after:
                continue
            true = interpolate_pose(truth[robot][before[-1]], before[-1], truth[robot][after[0]], after[0], track.t)
            errors.append(math.hypot(track.x - true.x, track.y - true.y))
    assert len(errors) >= 150
    assert sorted(errors)[len(errors) // 2] < 0.01  # median under 1 cm
    assert max(errors) < 0.05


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
    samples: list[tuple[int, Pose2]] = []
    lock = threading.Lock()

    def on_truth(sample: zenoh.Sample) -> None:
        m = decode(Truth, sample.payload.to_bytes(), KEYS.sim_truth("r1"))
        with lock:
            samples.append((m.t, Pose2(m.x, m.y, m.theta)))

    sub = session.declare_subscriber(KEYS.sim_truth("r1"), on_truth)
    try:
        sent = swarm_cli("send", "r1", "stop", "--connect", endpoint)
        assert sent.returncode == 0, sent.stderr
        sent_at = time.time_ns()

        def standing_still() -> bool:
            # truth over the last 0.5 s of sim time, all of it after the stop was sent, does not move
            with lock:
                recent = [(t, p) for t, p in samples if t > sent_at]
            if not recent or (recent[-1][0] - recent[0][0]) < 0.5e9:
                return False
            window = [p for t, p in recent if t >= recent[-1][0] - 0.5e9]
            first = window[0]
            return all(math.hypot(p.x - first.x, p.y - first.y) < 1e-6 and abs(p.theta - first.theta) < 1e-6
                       for p in window)

        wait_until(standing_still, 5.0, "r1's sim truth to stop moving after `swarm send r1 stop`")
        resumed = swarm_cli("send", "r1", "resume", "--connect", endpoint)
        assert resumed.returncode == 0, resumed.stderr
    finally:
        sub.undeclare()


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


def test_sigterm_stops_everything_cleanly(swarm: tuple[SwarmProcess, str, zenoh.Session]) -> None:
    up, _, _ = swarm
    kids = children_of(up.pid)
    assert len(kids) == 8, f"expected router, sim, navigator, observer and 4 robots, found {len(kids)} children"
    start = time.monotonic()
    up.proc.send_signal(signal.SIGTERM)
    code = up.proc.wait(timeout=10)
    elapsed = time.monotonic() - start
    assert code == 0, up.output()[-3000:]
    assert elapsed < 5.0
    assert "not every daemon exited cleanly" not in up.output()
    assert not [k for k in kids if pid_alive(k)]
