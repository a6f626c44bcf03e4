"""System test: a robot's run recorded (the simulator's camera frames and encoders, the robot's
poses), then its frames replayed by `swarm replay` into a fresh router and a fresh `swarm robot
--camera sim`, twice: each replay gives the recorded run's poses, frame by frame, within half a
millimetre (a regression test on a recorded run: a change in the locator or the filter beyond that
fails it). On a quiet machine the two replays agree to the bit (50 of 50 poses, measured); on a
busy one a robot that takes a frame's odometry a little later fuses a slightly different history,
so bit equality is not asserted (a replay against the recorded run, quiet: 75 um at most). The
replayed robot's filter starts at the first replayed frame, the recorded one had run before."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon
from swarm.core.schema import decode
from swarm.core.testing import SwarmProcess, free_port, get_json, open_client, swarm_cli, wait_until
from swarm.recording.run_reader import RunReader

pytestmark = pytest.mark.system
KEYS = Keys()
Pose = tuple[float, float, float]


def up(spawn: Callable[..., SwarmProcess], endpoint: str, name: str, *, sim: bool) -> None:
    spawn("router", "--listen", endpoint, name=f"router-{name}")
    if sim:
        spawn("sim", "--robots", "1", "--connect", endpoint, "overhead.enabled=false", name="sim")
    spawn("robot", "--id", "r1", "--behaviour", "idle", "--connect", endpoint, name=f"robot-{name}")


def replayed_poses(spawn: Callable[..., SwarmProcess], run: Path, name: str) -> dict[int, Pose]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up(spawn, endpoint, name, sim=False)
    got: dict[int, Pose] = {}
    lock = threading.Lock()

    def on_pose(s: zenoh.Sample) -> None:
        m = decode(PoseBeacon, s.payload.to_bytes(), str(s.key_expr))
        with lock:
            got[m.t] = (m.x, m.y, m.theta)

    with open_client(endpoint) as session:
        wait_until(lambda: get_json(session, f"{KEYS.robot_status('r1')}?format=json"), 30.0, "the robot up")
        session.declare_subscriber(KEYS.robot_pose_beacon("r1"), on_pose)
        # at half speed: a robot that drops a frame on a busy machine would fuse another history
        done = swarm_cli("replay", str(run), "--keys", "swarm/sim/**", "--keys", "swarm/beacon/*", "--rate", "0.5",
                         "--connect", endpoint, timeout=60)
        assert done.returncode == 0, done.stderr
        frames = sum(1 for s in RunReader(run).samples(lambda k: k.startswith("swarm/sim/camera/")))
        wait_until(lambda: len(got) >= 0.8 * frames, 10.0, "the replayed frames' poses")
    with lock:
        return dict(got)


def test_a_recorded_robot_run_replays_to_the_same_poses(spawn: Callable[..., SwarmProcess], tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up(spawn, endpoint, "recorded", sim=True)
    run = tmp_path / "run.mcap"
    with open_client(endpoint) as session:
        wait_until(lambda: get_json(session, f"{KEYS.robot_status('r1')}?format=json"), 30.0, "the robot up")
        seen: list[int] = []
        sub = session.declare_subscriber(KEYS.robot_pose_beacon("r1"), lambda s: seen.append(1))
        wait_until(lambda: len(seen) >= 10, 30.0, "the robot localized")
        sub.undeclare()
    done = swarm_cli("record", "-o", str(run), "--duration", "4", "--connect", endpoint, "swarm/sim/camera/r1",
                     "swarm/sim/encoders/r1", "swarm/beacon/*", KEYS.robot_pose_beacon("r1"), timeout=60)
    assert done.returncode == 0 and " 0 dropped" in done.stderr, done.stderr
    ours = RunReader(run).samples(lambda k: k.endswith("pose/beacon"))
    recorded = {m.t: (m.x, m.y, m.theta) for m in (decode(PoseBeacon, s.payload, s.key) for s in ours)}
    first = replayed_poses(spawn, run, "replay-1")
    second = replayed_poses(spawn, run, "replay-2")
    for replay in (first, second):
        also = [t for t in replay if t in recorded]
        assert len(also) >= 0.8 * len(recorded), f"{len(also)} of the {len(recorded)} recorded frames' poses"
        worst = max(max(abs(a - b) for a, b in zip(replay[t], recorded[t])) for t in also)
        assert worst < 5e-4, f"replayed poses {worst * 1e3:.3f} mm / mrad from the recorded run's"
    common = set(first) & set(second)
    assert max(max(abs(a - b) for a, b in zip(first[t], second[t])) for t in common) < 5e-4
