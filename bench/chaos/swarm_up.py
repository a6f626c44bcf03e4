"""The swarm under test: one ``swarm up`` on a free port, and a client session recording what it serves."""

from __future__ import annotations

import os
import signal
import time
from contextlib import suppress
from pathlib import Path

import zenoh

from bench.chaos.common import FRESH_S, KEYS, POLL
from swarm.core.errors import BenchError
from swarm.core.host_messages import HostStatus
from swarm.core.messages import PoseGlobal, SwarmState, Track
from swarm.core.schema import decode
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_one, listening, open_client, wait_until


class Swarm:
    """One ``swarm up`` on a free port, and a client session recording global poses and tracks."""

    def __init__(self, robots: int, tmp: Path) -> None:
        self.ids = tuple(f"r{i + 1}" for i in range(robots))
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.up = SwarmProcess(["up", "--listen", self.endpoint, "--robots", str(robots), "--http", "off",
                                "--explorer", "none", "--log-dir", str(tmp / "logs"), "--quiet"], tmp / "up.log",
                               new_session=True)
        self.session: zenoh.Session | None = None
        self.poses: SampleRecorder[PoseGlobal] | None = None  # received at (monotonic)
        self.tracks: SampleRecorder[Track] | None = None  # their capture times (ns)
        self.stopped: set[int] = set()  # pids we SIGSTOPped, to SIGCONT at cleanup

    def open(self) -> None:
        wait_until(lambda: listening(self.port) or self.up.proc.poll() is not None, 30.0, "swarm up's router", POLL)
        if self.up.proc.poll() is not None:
            raise BenchError(f"swarm up exited with {self.up.proc.returncode}: {self.up.output()[-2000:]}")
        self.session = open_client(self.endpoint, timeout=15.0)
        self.poses = SampleRecorder(self.session, KEYS.pattern("robot_pose_global"), PoseGlobal, keys=KEYS)
        self.tracks = SampleRecorder(self.session, KEYS.pattern("observer_track"), Track, keys=KEYS)

    def close(self) -> int:
        for pid in self.stopped:
            with suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
        if self.session is not None:
            self.session.close()
        return self.up.stop(timeout=20.0)

    def pose_times(self, rid: str) -> list[float]:
        """When each of ``rid``'s global poses was received (monotonic s), in order."""
        assert self.poses is not None
        return [r.received for r in self.poses.snapshot() if r.id == rid]

    def track_times(self, rid: str) -> list[int]:
        """The capture times (ns) of ``rid``'s tracks received, in order."""
        assert self.tracks is not None
        return [m.t for m in self.tracks.values(rid)]

    def state(self) -> SwarmState | None:
        assert self.session is not None
        return get_one(self.session, SwarmState, KEYS.state())

    def child(self, role: str, id_: str) -> tuple[int, str, bool] | None:
        """(pid, state, frozen) of a supervised daemon, from every host/*/status."""
        assert self.session is not None
        for r in self.session.get(KEYS.pattern("host_status"), timeout=1.0):
            if r.ok is None:
                continue
            st = decode(HostStatus, r.ok.payload.to_bytes(), str(r.ok.key_expr))
            for c in st.children:
                if c.role == role and c.id == id_:
                    return c.pid, c.state, c.frozen
        return None

    def pid(self, role: str, id_: str) -> int:
        """The pid of a running supervised daemon (waiting up to 5 s for one)."""
        def running() -> int:
            c = self.child(role, id_)
            return c[0] if c is not None and c[1] == "running" else 0

        return wait_until(running, 5.0, f"{role} {id_} running in host status", POLL)

    def fresh(self, st: SwarmState | None, ids: tuple[str, ...], after_ns: int = 0) -> bool:
        return st is not None and all(
            rid in st.robots and st.robots[rid].alive and st.robots[rid].age is not None
            and st.robots[rid].age < FRESH_S and (st.robots[rid].t or 0) > after_ns  # type: ignore[operator]
            for rid in ids)

    def received(self, ids: tuple[str, ...], start: float, end: float) -> int:
        assert self.poses is not None
        return sum(1 for r in self.poses.snapshot() if r.id in ids and start <= r.received <= end)

    def baseline(self, seconds: float) -> dict[str, float]:
        """Each robot's global-pose rate (Hz) over the next ``seconds``, the state whole throughout."""
        wait_until(lambda: self.fresh(self.state(), self.ids), 30.0, "the state whole before the fault", POLL)
        start = time.monotonic()
        time.sleep(seconds)  # the measurement window, not a synchronisation
        end = time.monotonic()
        return {r: self.received((r,), start, end) / (end - start) for r in self.ids}


def lost(sw: Swarm, rates: dict[str, float], ids: tuple[str, ...], start: float, end: float) -> float:
    expected = sum(rates[r] for r in ids) * (end - start)
    return max(0.0, expected - sw.received(ids, start, end))
