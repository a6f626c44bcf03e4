"""What a recorded run holds for an evaluation: each robot's served global poses, its true poses
(the simulator's ``sim/truth``, or a motion-capture CSV), its tasks, and the beacons' poses in G.

The motion-capture CSV (docs/recording.md): a header ``t,id,x,y,theta`` and one row per robot and
capture, ``t`` in seconds since the Unix epoch on the robots' clock (the clock of the poses' ``t``),
``x``, ``y`` in metres and ``theta`` in radians, all in the global frame G.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from swarm.core.errors import KeyExprError, RunFileError, SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import Beacon, PoseGlobal, TaskReport
from swarm.core.schema import decode
from swarm.core.sim_messages import Truth
from swarm.recording.run_reader import RunReader

FloatArray = npt.NDArray[np.float64]
MOCAP_COLUMNS = ("t", "id", "x", "y", "theta")
EVALUATED = frozenset({"robot_pose_global", "sim_truth", "robot_task", "beacon"})  # the kinds read


@dataclass
class Track:
    """One robot's timed poses: ``t`` (ns), ``x``, ``y`` (m), ``theta`` (rad), sorted by time;
    ``beacon``: the beacon each pose was fixed on ("" where none)."""

    t: npt.NDArray[np.int64]
    x: FloatArray
    y: FloatArray
    theta: FloatArray
    beacon: list[str] = field(default_factory=list)

    @classmethod
    def of(cls, rows: list[tuple[int, float, float, float, str]]) -> Track:
        rows = sorted(rows, key=lambda r: r[0])
        return cls(t=np.array([r[0] for r in rows], dtype=np.int64), x=np.array([r[1] for r in rows]),
                   y=np.array([r[2] for r in rows]), theta=np.array([r[3] for r in rows]),
                   beacon=[r[4] for r in rows])

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class RunTracks:
    """A run's robots: ``poses`` and ``truth`` per robot, ``tasks`` per robot as (start ns, end ns,
    task, state) and ``beacons`` as id -> [(t ns, X_b, Y_b)] (B's origin in G over time);
    ``rejected``: samples that failed their schema, by key kind; ``truncated``: the file was cut."""

    poses: dict[str, Track]
    truth: dict[str, Track]
    tasks: dict[str, list[tuple[int, int, str, str]]]
    beacons: dict[str, list[tuple[int, float, float]]]
    rejected: dict[str, int]
    truncated: bool = False


def read_run_tracks(reader: RunReader, keys: Keys, *, fixes_only: bool = False,
                    progress: Callable[[], None] | None = None) -> RunTracks:
    """The tracks in ``reader``'s run (``fixes_only``: only poses computed from a fix)."""
    poses: dict[str, list[tuple[int, float, float, float, str]]] = defaultdict(list)
    truth: dict[str, list[tuple[int, float, float, float, str]]] = defaultdict(list)
    reports: dict[str, list[TaskReport]] = defaultdict(list)
    beacons: dict[str, list[tuple[int, float, float]]] = defaultdict(list)
    rejected: dict[str, int] = defaultdict(int)

    def wanted(key: str) -> bool:
        try:
            return keys.parse(key).kind in EVALUATED
        except KeyExprError:
            return False
    for s in reader.samples(wanted):
        if progress is not None:
            progress()
        if s.delete:
            continue
        try:
            parsed = keys.parse(s.key)
        except KeyExprError:
            continue
        try:
            if parsed.kind == "robot_pose_global":
                p = decode(PoseGlobal, s.payload, s.key)
                if p.fix or not fixes_only:
                    poses[parsed.ids["robot"]].append((p.t, p.x, p.y, p.theta, p.beacon))
            elif parsed.kind == "sim_truth":
                m = decode(Truth, s.payload, s.key)
                truth[parsed.ids["robot"]].append((m.t, m.x, m.y, m.theta, ""))
            elif parsed.kind == "robot_task":
                reports[parsed.ids["robot"]].append(decode(TaskReport, s.payload, s.key))
            elif parsed.kind == "beacon":
                b = decode(Beacon, s.payload, s.key)
                beacons[parsed.ids["beacon"]].append((b.t, b.pose[0], b.pose[1]))
        except SchemaError:
            rejected[parsed.kind] += 1
    return RunTracks(poses={r: Track.of(v) for r, v in poses.items()}, truth={r: Track.of(v) for r, v in truth.items()},
                     tasks={r: task_intervals(v) for r, v in reports.items()}, beacons=dict(beacons),
                     rejected=dict(rejected), truncated=reader.truncated)


def task_intervals(reports: list[TaskReport]) -> list[tuple[int, int, str, str]]:
    """(start, end, task, how it ended) of each task: from a ``working`` report to the next
    ``done`` or ``failed`` (a task still working at the end of the run is left out)."""
    out: list[tuple[int, int, str, str]] = []
    start: TaskReport | None = None
    for r in sorted(reports, key=lambda r: r.t):
        if r.state == "working":
            start = start or r
        elif start is not None:
            out.append((start.t, r.t, start.task, r.state))
            start = None
    return out


def read_mocap_csv(path: str | Path) -> dict[str, Track]:
    """True poses from a motion-capture CSV (the module's docstring); RunFileError naming the row
    for a bad file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise RunFileError(f"{path}: cannot read the motion-capture file: {exc.strerror}") from None
    rows: dict[str, list[tuple[int, float, float, float, str]]] = defaultdict(list)
    reader = csv.DictReader(text.splitlines())
    if reader.fieldnames is None or not set(MOCAP_COLUMNS) <= set(reader.fieldnames):
        raise RunFileError(f"{path}: a motion-capture CSV needs the header {','.join(MOCAP_COLUMNS)}")
    for n, row in enumerate(reader, start=2):
        try:
            t, x, y, theta = (float(row[c]) for c in ("t", "x", "y", "theta"))
        except (TypeError, ValueError):
            raise RunFileError(f"{path}:{n}: t, x, y, theta must be numbers, got {row}") from None
        if not all(math.isfinite(v) for v in (t, x, y, theta)) or not row["id"]:
            raise RunFileError(f"{path}:{n}: a row needs an id and finite numbers, got {row}")
        rows[row["id"]].append((round(t * 1e9), x, y, theta, ""))
    if not rows:
        raise RunFileError(f"{path}: no rows")
    return {r: Track.of(v) for r, v in rows.items()}
