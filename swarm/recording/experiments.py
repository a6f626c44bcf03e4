"""The source paper's localization experiments, run on the simulated swarm and recorded
(``swarm up --experiment NAME``; Duan et al. 2023, sections 4.3-4.4).

| name | robots | what they do | the paper's |
| --- | --- | --- | --- |
| ``duan-static`` | 8 | stand still 30 s, two at each of 0.3, 0.6, 0.9, 1.2 m from B's origin | Fig. 8 (32 places) |
| ``duan-straight`` | 1 | a 0.75 m straight line, five times (there and back, turned between) | Table 1, Fig. 9 |
| ``duan-square`` | 1 | a 0.8 m square, five times | Table 2, Fig. 10 |
| ``duan-swarm`` | 5 | a semicircle of 0.5 m each, all at once | Table 3, Fig. 11 |

The robots' cameras are as built, not as designed (``as_built_camera``): mounted half a degree off
vertical about each axis, the principal point 4 px off the centre (a hand-assembled robot's
tolerances, chosen before any run, not fitted to the paper's figures), rendered so by the
simulator, while each robot's locator assumes the nominal camera file, as the paper's robots do
(it names the camera's mounting bias as a cause of its errors). Without it the simulated errors
are tenths of a millimetre: the simulator and the locator would share one camera model.

The robots stand idle (their own behaviour off) at the experiment's start poses; the runner
waits until every robot is localized, records the run (``swarm.recording.recorder``: poses,
odometry, tasks, truth, beacons), sends each step's commands (``robot/{id}/cmd``) and waits for
each robot's task report (``robot/{id}/task``) before the next, then closes the file. Each
trajectory driven is one task, so ``swarm eval RUN.mcap --tasks trajectory`` gives one row per
trial, as the paper's tables do (the drives back to the start are waypoint tasks, left out).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import msgpack
import zenoh

from swarm.core.camera import CameraInfo
from swarm.core.errors import SupervisionError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.messages import Command, TaskReport
from swarm.core.runtime import msgpack_publisher
from swarm.core.schema import decode, encode
from swarm.recording.recorder import RecordStats, record
from swarm.recording.run_writer import RunWriter

BEACON_IN_GLOBAL = Pose2(1.5, 1.5, 0.5236)  # the simulator's default beacon pose (swarm.sim.config)
AS_BUILT_TILT_RAD = math.radians(0.5)  # the camera's mount off vertical, about each axis
AS_BUILT_CENTRE_PX = 4.0  # its principal point off the image centre, in u and in v
RECORDED = ("robot/*/pose/**", "robot/*/odom", "robot/*/task", "sim/truth/*", "beacon/*")


@dataclass(frozen=True)
class Step:
    """Commands sent at once (one per robot, in B), then a wait for every one's task to end."""

    commands: tuple[tuple[str, Command], ...] = ()
    hold_s: float = 0.0  # or: only wait this long (a static experiment)


@dataclass(frozen=True)
class Experiment:
    name: str
    starts_in_beacon: tuple[tuple[float, float, float], ...]  # x, y, theta in B of each robot r1..rN
    steps: tuple[Step, ...]

    @property
    def robots(self) -> int:
        return len(self.starts_in_beacon)

    def starts_in_global(self, beacon_in_global: Pose2 = BEACON_IN_GLOBAL) -> list[tuple[float, float, float]]:
        out = []
        for x, y, theta in self.starts_in_beacon:
            p = beacon_in_global.compose(Pose2(x, y, theta))
            out.append((round(p.x, 4), round(p.y, 4), round(p.theta, 4)))
        return out


def _cmd(**kw: object) -> Command:
    return Command(t=0, **kw)  # type: ignore[arg-type]


def _static() -> Experiment:
    starts = []
    for i, r in enumerate((0.3, 0.6, 0.9, 1.2)):
        for k in range(2):
            a = math.radians(45.0 * (2 * i + k) + 22.5 * k)
            starts.append((r * math.cos(a), r * math.sin(a), a))
    return Experiment("duan-static", tuple(starts), (Step(hold_s=30.0),))


def _straight() -> Experiment:
    """Straight lines of 0.75 m, one way then back on a line 0.3 m beside it (each turn two
    waypoints: a straight line goes along the heading the robot stands at)."""
    def go(x: float, y: float) -> Step:
        return Step((("r1", _cmd(kind="waypoint", x=x, y=y, frame="beacon")),))
    run = Step((("r1", _cmd(kind="trajectory", shape="straight", size=0.75, frame="beacon")),))
    there, back = (go(0.3, 0.3), go(0.15, 0.3)), (go(-0.6, 0.0), go(-0.45, 0.0))  # facing -x, then +x again
    return Experiment("duan-straight", ((-0.45, 0.0, 0.0),), (run, *there, run, *back) * 2 + (run,))


def _square() -> Experiment:
    run = Step((("r1", _cmd(kind="trajectory", shape="square", size=0.8, frame="beacon")),))
    return Experiment("duan-square", ((-0.4, -0.4, 0.0),), (run,) * 5)


def _swarm() -> Experiment:
    starts = tuple((-0.25 + 0.25 * k, -0.4, math.pi / 2) for k in range(5))  # each curves left, within view
    run = Step(tuple((f"r{k + 1}", _cmd(kind="trajectory", shape="semicircle", size=0.5, frame="beacon"))
                     for k in range(5)))
    return Experiment("duan-swarm", starts, (run,))


def as_built_camera(nominal: CameraInfo) -> CameraInfo:
    """``nominal`` as a robot's camera is really built: tilted and off-centre (the module's docstring)."""
    k = list(nominal.camera_matrix)
    k[2] += AS_BUILT_CENTRE_PX
    k[5] -= AS_BUILT_CENTRE_PX
    mount = dataclasses.replace(nominal.mount, pitch=nominal.mount.pitch + AS_BUILT_TILT_RAD,
                                roll=nominal.mount.roll - AS_BUILT_TILT_RAD)
    return dataclasses.replace(nominal, camera_matrix=tuple(k), mount=mount, name=f"{nominal.name}_as_built")


EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (_static(), _straight(), _square(), _swarm())}


def wait_localized(session: zenoh.Session, keys: Keys, robots: list[str], stop: threading.Event,
                   timeout: float = 120.0) -> None:
    """Until ``swarm/state`` has every robot with a fresh pose; SupervisionError after ``timeout``."""
    deadline = time.monotonic() + timeout
    while not stop.is_set() and time.monotonic() < deadline:
        replies = [r.ok for r in session.get(keys.state(), timeout=2.0) if r.ok is not None]
        state = msgpack.unpackb(replies[0].payload.to_bytes()).get("robots", {}) if replies else {}
        if all(r in state and state[r]["x"] is not None and not state[r]["lost"] for r in robots):
            return
        stop.wait(0.5)  # asking again, not synchronising
    if not stop.is_set():
        raise SupervisionError(f"the experiment's robots were not all localized within {timeout:.0f} s")


def run_experiment(session: zenoh.Session, keys: Keys, exp: Experiment, out: Path, stop: threading.Event, *,
                   say: Callable[[str], None] = print, task_timeout: float = 120.0) -> RecordStats:
    """Wait for the robots, record ``exp``'s run into ``out`` while its steps run; the recording's stats."""
    robots = [f"r{i}" for i in range(1, exp.robots + 1)]
    wait_localized(session, keys, robots, stop)
    ended: dict[str, TaskReport] = {}
    began: dict[str, int] = {}  # each robot's task begun since its command was sent (its t)
    sent_ns = [0]
    cond = threading.Condition()

    def on_task(s: zenoh.Sample) -> None:
        try:
            rid = keys.parse(str(s.key_expr)).ids["robot"]
            msg = decode(TaskReport, s.payload.to_bytes(), str(s.key_expr))
        except Exception:  # a bad report is not this runner's to count: the robot's own status does
            return
        with cond:  # the reports of this step's tasks: begun after the command, then ended
            if msg.state == "working" and msg.t >= sent_ns[0]:
                began[rid] = msg.t
            elif msg.state != "working" and rid in began and msg.t >= began[rid]:
                ended[rid] = msg
                cond.notify_all()

    done_recording = threading.Event()
    stats: list[RecordStats] = []
    with out.open("wb") as stream:
        writer = RunWriter(stream, keys, recorded=" ".join(f"{keys.prefix}/{k}" for k in RECORDED))
        recorder = threading.Thread(target=lambda: stats.append(record(
            session, [f"{keys.prefix}/{k}" for k in RECORDED], writer, done_recording)), daemon=True)
        recorder.start()
        sub = session.declare_subscriber(keys.pattern("robot_task"), on_task)
        pubs = {r: msgpack_publisher(session, keys.robot_cmd(r), block=True) for r in robots}
        try:
            stop.wait(1.0)  # a second of the robots standing before the first command (recorded)
            for n, step in enumerate(exp.steps, start=1):
                if stop.is_set():
                    break
                say(f"experiment {exp.name}: step {n}/{len(exp.steps)}")
                if step.hold_s:
                    stop.wait(step.hold_s)
                    continue
                with cond:
                    ended.clear()
                    began.clear()
                    sent_ns[0] = time.time_ns()
                for rid, cmd in step.commands:
                    pubs[rid].put(encode(dataclasses.replace(cmd, t=time.time_ns())))
                waiting = {rid for rid, _ in step.commands}
                deadline = time.monotonic() + task_timeout
                with cond:
                    while not stop.is_set() and not waiting <= set(ended) and time.monotonic() < deadline:
                        cond.wait(0.2)
                failed = {rid: m.reason for rid, m in ended.items() if m.state == "failed"}
                if failed or not waiting <= set(ended):
                    say(f"experiment {exp.name}: step {n}: {failed or 'no task report within the time-out'}")
            stop.wait(1.0)  # and a second after the last
        finally:
            sub.undeclare()
            for pub in pubs.values():
                pub.undeclare()
            done_recording.set()
            recorder.join(30.0)
    return stats[0] if stats else RecordStats(0, 0, 0, 0, 0.0)
