"""The paper's errors (Duan eq. 10-11) of served poses against truth, per robot and trial."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from swarm.core.errors import RunFileError
from swarm.core.messages import TaskReport
from swarm.recording.evaluation import Stats, csv_text, evaluate, markdown, table_rows, truth_at
from swarm.recording.run_tracks import RunTracks, Track, read_mocap_csv, task_intervals

S = 1_000_000_000


def line_track(times_s: np.ndarray, dx: float = 0.0, dtheta: float = 0.0, beacon: str = "") -> Track:
    t = (times_s * S).astype(np.int64)
    return Track(t=t, x=0.1 * times_s + dx, y=np.zeros(len(t)), theta=np.full(len(t), math.pi - 0.01 + dtheta),
                 beacon=[beacon] * len(t))


def test_errors_against_interpolated_truth() -> None:
    truth = line_track(np.arange(0, 10, 0.1))
    poses = line_track(np.arange(0.05, 9.0, 0.2), dx=0.01, dtheta=math.radians(2.0), beacon="b1")
    run = RunTracks(poses={"r1": poses}, truth={"r1": truth}, tasks={}, beacons={"b1": [(0, 0.5, 0.0)]}, rejected={})
    ev = evaluate(run)
    (trial,) = ev.trials
    assert trial.label == "run" and len(trial.t) == len(poses)
    assert np.allclose(trial.e_pos, 0.01)  # between truth samples: interpolated, not the nearest
    # the heading wraps across +-pi: 2 degrees, not 358
    assert np.allclose(np.degrees(trial.e_ang), 2.0)
    assert np.allclose(trial.beacon_distance, np.abs(trial.true_xy[:, 0] - 0.5))
    pos = trial.pos_stats_cm()
    assert pos.n == len(poses) and pos.mean == pytest.approx(1.0) and pos.var == pytest.approx(0.0, abs=1e-9)


def test_poses_outside_the_truth_or_across_a_gap_are_not_scored() -> None:
    times = np.concatenate([np.arange(0, 2, 0.1), np.arange(5, 7, 0.1)])  # a 3 s gap in the truth
    truth = line_track(times)
    poses = line_track(np.array([-1.0, 0.55, 3.0, 5.55, 8.0]))
    ok, *_ = truth_at(truth, poses.t)
    assert ok.tolist() == [False, True, False, True, False]
    ev = evaluate(RunTracks(poses={"r1": poses}, truth={"r1": truth}, tasks={}, beacons={}, rejected={}))
    assert ev.unscored == {"r1": 3} and len(ev.trials[0].t) == 2


def test_trials_are_the_robots_tasks() -> None:
    reports = [TaskReport(t=1 * S, task="trajectory", state="working"), TaskReport(t=3 * S, task="trajectory",
               state="done"), TaskReport(t=4 * S, task="trajectory", state="working"),
               TaskReport(t=6 * S, task="trajectory", state="failed", reason="stop"),
               TaskReport(t=8 * S, task="waypoint", state="working")]  # still running at the end: left out
    spans = task_intervals(reports)
    assert spans == [(1 * S, 3 * S, "trajectory", "done"), (4 * S, 6 * S, "trajectory", "failed")]
    truth = line_track(np.arange(0, 10, 0.1))
    poses = line_track(np.arange(0, 10, 0.5), dx=0.02)
    ev = evaluate(RunTracks(poses={"r1": poses}, truth={"r1": truth}, tasks={"r1": spans}, beacons={}, rejected={}))
    assert [(t.trial, t.label, len(t.t)) for t in ev.trials] == [(1, "trajectory done", 5), (2, "trajectory failed", 5)]
    rows = table_rows(ev)
    assert [(r["robot"], r["trial"]) for r in rows] == [("r1", "1"), ("r1", "2"), ("r1", "all"), ("all", "all")]
    assert rows[-1]["n"] == 10 and rows[-1]["pos_mean_cm"] == pytest.approx(2.0)
    text = markdown(rows)
    assert "Average Position Error (cm)" in text and "| r1 | 1 | trajectory done | 5 | 2.00 |" in text
    assert csv_text(rows).splitlines()[0].startswith("robot,trial,task,n,pos_mean_cm")


def test_stats_are_the_papers() -> None:
    s = Stats.of(np.array([1.0, 2.0, 3.0, 4.0]))
    assert (s.n, s.mean, s.var, s.min, s.max) == (4, 2.5, 1.25, 1.0, 4.0)
    assert s.p90 == pytest.approx(3.7)
    assert math.isnan(Stats.of(np.zeros(0)).mean)


def test_mocap_csv(tmp_path: Path) -> None:
    good = tmp_path / "mocap.csv"
    good.write_text("t,id,x,y,theta\n1.5,r1,0.1,0.2,0.3\n1.0,r1,0.0,0.2,0.3\n1.2,r2,1,1,0\n")
    tracks = read_mocap_csv(good)
    assert tracks["r1"].t.tolist() == [1_000_000_000, 1_500_000_000] and len(tracks["r2"]) == 1
    for text, why in [("a,b\n1,2\n", "header"), ("t,id,x,y,theta\n1,r1,x,0,0\n", ":2:"),
                      ("t,id,x,y,theta\n1,r1,nan,0,0\n", "finite"), ("t,id,x,y,theta\n", "no rows")]:
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(RunFileError, match=why):
            read_mocap_csv(bad)
    with pytest.raises(RunFileError, match="cannot read"):
        read_mocap_csv(tmp_path / "absent.csv")
