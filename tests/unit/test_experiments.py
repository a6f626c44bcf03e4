"""swarm.recording.experiments: the paper's experiments as the simulated swarm runs them."""

from __future__ import annotations

import math

import numpy as np

from swarm.core.messages import TaskReport
from swarm.recording.evaluation import evaluate
from swarm.recording.experiments import BEACON_IN_GLOBAL, EXPERIMENTS
from swarm.recording.run_tracks import RunTracks, Track, task_intervals


def test_every_experiment_starts_its_robots_near_the_beacon_and_commands_only_them() -> None:
    assert set(EXPERIMENTS) == {"duan-static", "duan-straight", "duan-square", "duan-swarm"}
    for exp in EXPERIMENTS.values():
        assert exp.robots >= 1 and exp.steps
        for x, y, _ in exp.starts_in_beacon:
            assert math.hypot(x, y) <= 1.25, exp.name  # inside the beacon's effective area (about 1.2-1.5 m)
        robots = {f"r{i}" for i in range(1, exp.robots + 1)}
        for step in exp.steps:
            assert step.hold_s > 0 or step.commands, exp.name
            assert {rid for rid, _ in step.commands} <= robots
        starts = exp.starts_in_global()
        assert len(starts) == exp.robots
        gx, gy, _ = starts[0]
        bx, by, _ = exp.starts_in_beacon[0]
        c, s = math.cos(BEACON_IN_GLOBAL.theta), math.sin(BEACON_IN_GLOBAL.theta)
        assert math.isclose(gx, BEACON_IN_GLOBAL.x + c * bx - s * by, abs_tol=1e-4)
        assert math.isclose(gy, BEACON_IN_GLOBAL.y + s * bx + c * by, abs_tol=1e-4)
    trials = [c for s in EXPERIMENTS["duan-straight"].steps for _, c in s.commands if c.kind == "trajectory"]
    assert len(trials) == 5 and {c.shape for c in trials} == {"straight"}
    assert len(EXPERIMENTS["duan-square"].steps) == 5
    assert len(EXPERIMENTS["duan-swarm"].steps[0].commands) == 5
    static = EXPERIMENTS["duan-static"].starts_in_beacon
    assert sorted({round(math.hypot(x, y), 3) for x, y, _ in static}) == [0.3, 0.6, 0.9, 1.2]


def test_eval_keeps_only_the_trials_of_the_tasks_asked_for() -> None:
    s = 1_000_000_000
    reports = [TaskReport(t=0, task="trajectory"), TaskReport(t=2 * s, task="trajectory", state="done"),
               TaskReport(t=3 * s, task="waypoint"), TaskReport(t=5 * s, task="waypoint", state="done"),
               TaskReport(t=6 * s, task="trajectory"), TaskReport(t=8 * s, task="trajectory", state="done")]
    t = np.arange(0, 9 * s, s // 10, dtype=np.int64)
    truth = Track(t=t, x=np.zeros(len(t)), y=np.zeros(len(t)), theta=np.zeros(len(t)))
    poses = Track(t=t, x=np.full(len(t), 0.01), y=np.zeros(len(t)), theta=np.zeros(len(t)), beacon=[""] * len(t))
    run = RunTracks(poses={"r1": poses}, truth={"r1": truth}, tasks={"r1": task_intervals(reports)}, beacons={},
                    rejected={})
    assert [tr.label for tr in evaluate(run).trials] == ["trajectory done", "waypoint done", "trajectory done"]
    only = evaluate(run, tasks=frozenset({"trajectory"})).trials
    assert [(tr.trial, tr.label) for tr in only] == [(1, "trajectory done"), (2, "trajectory done")]
    assert evaluate(run, tasks=frozenset({"goto-site"})).trials == []  # no such task: no trial, not the whole run
