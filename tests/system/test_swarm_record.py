"""System test: 10 s of the real `swarm up` recorded by `swarm record`, replayed into a fresh router
(the same samples in the same order), and evaluated by `swarm eval` (the errors computed live, from
the same poses and truth as they arrived, within 1 %)."""

from __future__ import annotations

import csv
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import zenoh

from swarm.core.messages import PoseGlobal
from swarm.core.sim_messages import Truth
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, open_client, swarm_cli, wait_until
from swarm.recording.evaluation import evaluate
from swarm.recording.run_reader import RunReader
from swarm.recording.run_tracks import RunTracks, Track, read_run_tracks
from tests.system.swarm_up_rig import KEYS, ROBOTS

pytestmark = pytest.mark.system
RECORDED = ["swarm/robot/*/pose/**", "swarm/robot/*/odom", "swarm/robot/*/task", "swarm/sim/truth/*",
            "swarm/beacon/*"]


def test_a_recorded_run_replays_the_same_and_evaluates_as_live(
        swarm: tuple[SwarmProcess, str, zenoh.Session], spawn: Callable[..., SwarmProcess], tmp_path: Path) -> None:
    _, endpoint, session = swarm
    run = tmp_path / "run.mcap"
    with SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal) as live_poses, \
            SampleRecorder(session, KEYS.pattern("sim_truth"), Truth) as live_truth:
        done = swarm_cli("record", "-o", str(run), "--duration", "10", "--connect", endpoint, *RECORDED, timeout=60)
        assert done.returncode == 0, done.stderr
    assert " 0 dropped" in done.stderr, done.stderr
    recorded = list(RunReader(run).samples())
    assert {s.key for s in recorded} >= {KEYS.robot_pose_global(r) for r in ROBOTS}

    # replayed into a fresh router: the same samples, in the same order
    fresh = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", fresh, name="fresh-router")
    got: list[tuple[str, bytes]] = []
    lock = threading.Lock()

    def on_sample(s: zenoh.Sample) -> None:
        with lock:
            got.append((str(s.key_expr), s.payload.to_bytes()))

    with open_client(fresh) as other:
        other.declare_subscriber("swarm/**", on_sample)
        replayed = swarm_cli("replay", str(run), "--rate", "0", "--connect", fresh, timeout=60)
        assert replayed.returncode == 0, replayed.stderr
        wait_until(lambda: len(got) >= len(recorded), 20.0, "every replayed sample")
    assert got == [(s.key, s.payload) for s in recorded]

    # swarm eval against the errors of the same poses as they arrived live
    out = tmp_path / "eval"
    ev_done = swarm_cli("eval", str(run), "--out", str(out), timeout=60)
    assert ev_done.returncode == 0, ev_done.stderr
    rows = {(r["robot"], r["trial"]): r for r in csv.DictReader((out / "eval.csv").read_text().splitlines())}
    recorded_t = {(s.key, s.captured_ns) for s in recorded}  # the live samples the recorder's window holds

    def track(values: list, keep: Callable[[object], bool] = lambda v: True) -> Track:
        return Track.of([(v.t, v.x, v.y, v.theta, getattr(v, "beacon", "")) for v in values if keep(v)])
    live = RunTracks(
        poses={r: track(live_poses.values(r), lambda v, r=r: (KEYS.robot_pose_global(r), v.t) in recorded_t)
               for r in ROBOTS},
        truth={r: track(live_truth.values(r), lambda v, r=r: (KEYS.sim_truth(r), v.t) in recorded_t) for r in ROBOTS},
        tasks=read_run_tracks(RunReader(run), KEYS).tasks, beacons={}, rejected={})  # the same trials
    trials = evaluate(live).trials
    assert {t.robot for t in trials} == set(ROBOTS)
    for trial in trials:
        row = rows[(trial.robot, str(trial.trial))]
        assert int(row["n"]) == pytest.approx(len(trial.t), rel=0.01), trial.robot
        assert float(row["pos_mean_cm"]) == pytest.approx(100.0 * float(np.mean(trial.e_pos)), rel=0.01), trial.robot
        assert float(row["ang_mean_deg"]) == pytest.approx(float(np.degrees(np.mean(trial.e_ang))), rel=0.01)
