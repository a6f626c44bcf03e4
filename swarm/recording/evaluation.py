"""The source paper's localization errors (Duan et al., eq. 10-11), per robot and trial. Pure.

E_pos = ||(x_s, y_s) - (x_a, y_a)|| and E_ang = |theta_s - theta_a| (wrapped to [0, pi]), between
each served global pose (s) and the true pose (a) at that pose's time ``t``: the truth
interpolated between its two samples around ``t`` (poses outside the truth's span, or between
samples more than ``max_gap_s`` apart, are not scored and are counted). A trial is one task of the
robot (a ``working`` report to its ``done`` or ``failed``: a trajectory driven once), or the whole
run for a robot that reported no task. Statistics per trial, per robot and over all: count, mean,
variance, min, max and 90th percentile, E_pos in cm (variance in cm²) and E_ang in degrees
(variance in deg²), the units of the paper's Tables 1-3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarm.recording.run_tracks import RunTracks, Track

FloatArray = npt.NDArray[np.float64]
MAX_GAP_S = 0.5


@dataclass(frozen=True)
class Stats:
    n: int
    mean: float
    var: float
    min: float
    max: float
    p90: float

    @classmethod
    def of(cls, values: FloatArray) -> Stats:
        if len(values) == 0:
            nan = math.nan
            return cls(0, nan, nan, nan, nan, nan)
        return cls(len(values), float(np.mean(values)), float(np.var(values)), float(np.min(values)),
                   float(np.max(values)), float(np.percentile(values, 90)))


@dataclass(frozen=True, eq=False)
class TrialErrors:
    """One robot's scored poses in one trial: times (ns), errors (E_pos m, E_ang rad), the
    estimated and true positions (m, in G) and each true position's distance from its beacon's
    origin (m; NaN when the beacon's pose is unknown)."""

    robot: str
    trial: int  # 1-based, per robot
    label: str  # the task and how it ended, or "run"
    t: npt.NDArray[np.int64]
    e_pos: FloatArray
    e_ang: FloatArray
    est_xy: FloatArray  # (N, 2)
    true_xy: FloatArray  # (N, 2)
    beacon_distance: FloatArray

    def pos_stats_cm(self) -> Stats:
        return Stats.of(100.0 * self.e_pos)

    def ang_stats_deg(self) -> Stats:
        return Stats.of(np.degrees(self.e_ang))


@dataclass(frozen=True)
class Evaluation:
    trials: list[TrialErrors]
    unscored: dict[str, int]  # poses with no truth around them, per robot
    no_truth: list[str]  # robots with poses and no truth at all

    def robots(self) -> list[str]:
        return sorted({t.robot for t in self.trials})


def truth_at(truth: Track, t: npt.NDArray[np.int64], max_gap_s: float = MAX_GAP_S
             ) -> tuple[npt.NDArray[np.bool_], FloatArray, FloatArray, FloatArray]:
    """Which of the times ``t`` the truth covers, and its x, y, theta there (interpolated; the
    heading along the shorter way round)."""
    if len(truth) == 0:
        empty = np.zeros(len(t))
        return np.zeros(len(t), dtype=bool), empty, empty, empty
    i = np.searchsorted(truth.t, t)
    lo, hi = np.clip(i - 1, 0, len(truth) - 1), np.clip(i, 0, len(truth) - 1)
    exact = (i < len(truth)) & (truth.t[hi] == t)
    inside = (i > 0) & (i < len(truth)) & ((truth.t[hi] - truth.t[lo]) <= max_gap_s * 1e9)
    ok = exact | inside
    rel = (t - truth.t[0]).astype(np.float64)
    times = (truth.t - truth.t[0]).astype(np.float64)
    theta = np.unwrap(truth.theta)
    th = np.interp(rel, times, theta)
    return ok, np.interp(rel, times, truth.x), np.interp(rel, times, truth.y), np.angle(np.exp(1j * th))


def _beacon_distance(run: RunTracks, poses: Track, xy: FloatArray) -> FloatArray:
    out = np.full(len(xy), np.nan)
    for n, (t, bid) in enumerate(zip(poses.t, poses.beacon)):
        history = run.beacons.get(bid)
        if not history:
            continue
        times = [h[0] for h in history]
        k = max(int(np.searchsorted(times, t, side="right")) - 1, 0)
        out[n] = math.hypot(xy[n, 0] - history[k][1], xy[n, 1] - history[k][2])
    return out


def evaluate(run: RunTracks, truth: dict[str, Track] | None = None, *, max_gap_s: float = MAX_GAP_S,
             tasks: frozenset[str] | None = None) -> Evaluation:
    """The errors of every robot's served poses against ``truth`` (default: the run's own);
    ``tasks``: only the trials of tasks of these kinds (e.g. ``trajectory``: not the drives back)."""
    truth = run.truth if truth is None else truth
    trials: list[TrialErrors] = []
    unscored: dict[str, int] = {}
    no_truth: list[str] = []
    for robot in sorted(run.poses):
        poses = run.poses[robot]
        if robot not in truth:
            no_truth.append(robot)
            continue
        ok, tx, ty, tth = truth_at(truth[robot], poses.t, max_gap_s)
        unscored[robot] = int(np.count_nonzero(~ok))
        e_pos = np.hypot(poses.x - tx, poses.y - ty)
        e_ang = np.abs(np.angle(np.exp(1j * (poses.theta - tth))))
        true_xy = np.column_stack([tx, ty])
        dist = _beacon_distance(run, poses, true_xy)
        intervals = run.tasks.get(robot) or []
        spans: list[tuple[int | None, int | None, str]] = [(a, b, f"{task} {state}") for a, b, task, state in intervals
                                                            if tasks is None or task in tasks]
        if not intervals:
            spans = [(None, None, "run")]
        for n, (a, b, label) in enumerate(spans, start=1):
            sel = ok.copy()
            if a is not None and b is not None:
                sel &= (poses.t >= a) & (poses.t <= b)
            if not sel.any():
                continue
            trials.append(TrialErrors(robot=robot, trial=n, label=label, t=poses.t[sel], e_pos=e_pos[sel],
                                      e_ang=e_ang[sel], est_xy=np.column_stack([poses.x, poses.y])[sel],
                                      true_xy=true_xy[sel], beacon_distance=dist[sel]))
    return Evaluation(trials=trials, unscored=unscored, no_truth=no_truth)


def _pooled(trials: list[TrialErrors]) -> tuple[Stats, Stats]:
    return (Stats.of(100.0 * np.concatenate([t.e_pos for t in trials])),
            Stats.of(np.degrees(np.concatenate([t.e_ang for t in trials]))))


def table_rows(ev: Evaluation) -> list[dict[str, object]]:
    """One row per trial, one per robot (its trials pooled, "all") and one over everything."""
    rows: list[dict[str, object]] = []

    def row(robot: str, trial: str, label: str, pos: Stats, ang: Stats) -> dict[str, object]:
        return {"robot": robot, "trial": trial, "task": label, "n": pos.n,
                "pos_mean_cm": pos.mean, "pos_var_cm2": pos.var, "pos_min_cm": pos.min, "pos_max_cm": pos.max,
                "pos_p90_cm": pos.p90, "ang_mean_deg": ang.mean, "ang_var_deg2": ang.var, "ang_min_deg": ang.min,
                "ang_max_deg": ang.max, "ang_p90_deg": ang.p90}

    for robot in ev.robots():
        mine = [t for t in ev.trials if t.robot == robot]
        for t in mine:
            rows.append(row(robot, str(t.trial), t.label, t.pos_stats_cm(), t.ang_stats_deg()))
        if len(mine) > 1:
            rows.append(row(robot, "all", "", *_pooled(mine)))
    if ev.trials:
        rows.append(row("all", "all", "", *_pooled(ev.trials)))
    return rows


COLUMNS = [("robot", "Robot"), ("trial", "No."), ("task", "task"), ("n", "poses"),
           ("pos_mean_cm", "Average Position Error (cm)"), ("pos_var_cm2", "Position Error Variance"),
           ("pos_min_cm", "min (cm)"), ("pos_max_cm", "max (cm)"), ("pos_p90_cm", "90th pct (cm)"),
           ("ang_mean_deg", "Average Heading Error (°)"), ("ang_var_deg2", "Heading Error Variance"),
           ("ang_min_deg", "min (°)"), ("ang_max_deg", "max (°)"), ("ang_p90_deg", "90th pct (°)")]


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.2f}"
    return str(value)


def markdown(rows: list[dict[str, object]]) -> str:
    """The rows as a Markdown table in the paper's layout (its columns first, then min, max, p90)."""
    lines = ["| " + " | ".join(title for _, title in COLUMNS) + " |", "|" + " --- |" * len(COLUMNS)]
    for r in rows:
        cells = [_cell(r[k]) for k, _ in COLUMNS]
        if r["robot"] == "all" or r["trial"] == "all":
            cells = [f"**{c}**" if c else c for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def csv_text(rows: list[dict[str, object]]) -> str:
    """The rows as CSV, full precision, a header of the field names."""
    keys = [k for k, _ in COLUMNS]
    out = [",".join(keys)]
    for r in rows:
        out.append(",".join("" if isinstance(r[k], float) and math.isnan(r[k]) else  # type: ignore[arg-type]
                            str(r[k]).replace(",", ";") for k in keys))
    return "\n".join(out) + "\n"
