"""A link cut between two ``swarm up FILE --host`` rooms in network namespaces joined by a veth pair.

A watcher (``python -m bench.chaos --watch``) runs inside room1's namespace and prints one JSON line
every ~0.1 s; the far robots must be lost after the cut (the near ones fresh) and back after the restore.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from functools import partial
from pathlib import Path
from typing import Any

import zenoh

from bench.chaos.common import FRESH_S, KEYS, POLL, say
from swarm.core.messages import SwarmState
from swarm.core.testing import ROOT, SwarmProcess, get_one, loopback_config, open_config, wait_until
from swarm.sim.netlab import FAR, NEAR, NetLab


def on_sigterm(*_: Any) -> None:
    raise SystemExit(143)  # so every finally runs: processes stopped, namespaces deleted


LAB = NetLab(tag=f"{os.getpid() % 100000}", subnet="10.214.0", prefix="cx")


class Watcher:
    """``python -m bench.chaos --watch`` run inside room1's namespace: its JSON lines, read on a thread."""

    def __init__(self, tmp: Path) -> None:
        self.proc = subprocess.Popen(
            [*LAB.exec_in("room1"), sys.executable, "-m", "bench.chaos", "--watch",
             LAB.endpoint("room1"), "--watch-ids", ",".join((*NEAR, *FAR))],
            stdout=subprocess.PIPE, stderr=open(tmp / "watch.log", "w"), stdin=subprocess.DEVNULL,  # noqa: SIM115
            text=True, cwd=ROOT, start_new_session=True)
        self.lock = threading.Lock()
        self.lines: list[dict[str, Any]] = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            try:
                doc = json.loads(line)
            except ValueError:
                continue
            with self.lock:
                self.lines.append(doc)

    def latest(self, after: float = 0.0) -> dict[str, Any] | None:
        with self.lock:
            return self.lines[-1] if self.lines and self.lines[-1]["t"] > after else None

    def poses_at(self, t: float) -> dict[str, int]:
        """Global poses counted by the watcher up to monotonic time ``t`` (its last line before)."""
        with self.lock:
            before = [doc for doc in self.lines if doc["t"] <= t]
        return before[-1]["poses"] if before else {}

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def watch_main(endpoint: str, ids: list[str]) -> int:
    """In a namespace: print one JSON line every ~0.1 s: monotonic time, each robot's state, poses so far."""
    signal.signal(signal.SIGTERM, on_sigterm)
    counts = dict.fromkeys(ids, 0)
    lock = threading.Lock()

    def on_pose(s: zenoh.Sample) -> None:
        rid = KEYS.parse(str(s.key_expr)).ids["robot"]
        with lock:
            if rid in counts:
                counts[rid] += 1

    session = open_config(loopback_config(connect=[endpoint]), timeout=60.0)
    try:
        session.declare_subscriber(KEYS.pattern("robot_pose_global"), on_pose)
        while True:
            st = get_one(session, SwarmState, KEYS.state())
            robots: dict[str, Any] = {} if st is None else {
                rid: {"fresh": e.alive and not e.lost and e.age is not None and e.age < FRESH_S,
                      "lost": e.lost or not e.alive} for rid, e in st.robots.items()}
            with lock:
                poses = dict(counts)
            print(json.dumps({"t": time.monotonic(), "robots": robots, "poses": poses}), flush=True)
            time.sleep(0.1)  # the sampling period of the watcher, not a synchronisation
    finally:
        session.close()


def link_cut(runs: int, window: float, tmp: Path) -> dict[str, list[float]]:
    path = LAB.deployment(tmp)
    out: dict[str, list[float]] = {"lost_after_s": [], "back_after_s": [], "poses_lost": []}

    def fresh(doc: dict[str, Any] | None, ids: tuple[str, ...]) -> bool:
        return doc is not None and all(doc["robots"].get(r, {}).get("fresh") for r in ids)

    def far_lost(doc: dict[str, Any] | None) -> bool:
        return doc is not None and all(doc["robots"].get(f, {}).get("lost") for f in FAR) and fresh(doc, NEAR)

    with LAB.namespaces():
        rooms = [SwarmProcess(["up", str(path), "--host", r, "--log-dir", str(tmp / r), "--quiet"], tmp / f"{r}.log",
                              prefix=LAB.exec_in(r), new_session=True)
                 for r in ("room1", "room2")]
        watcher = None
        try:
            watcher = Watcher(tmp)
            w = watcher
            wait_until(lambda: fresh(w.latest(), (*NEAR, *FAR)), 120.0, "all four robots fresh in room1", 0.1)
            for i in range(runs):
                start = time.monotonic()
                time.sleep(window)  # the baseline window for the far robots' pose rate
                end = time.monotonic()
                c0, c1 = w.poses_at(start), w.poses_at(end)
                rate = sum(c1.get(r, 0) - c0.get(r, 0) for r in FAR) / (end - start)
                LAB.set_link(False)
                t0 = time.monotonic()
                try:
                    wait_until(partial(lambda t: far_lost(w.latest(t)), t0), 30.0, "far robots lost, near ones fresh",
                               POLL)
                    t_lost = time.monotonic()
                finally:
                    LAB.set_link(True)
                t_up = time.monotonic()
                wait_until(partial(lambda t: fresh(w.latest(t), (*NEAR, *FAR)), t_up), 60.0,
                           "far robots back after restore", POLL)
                t1 = time.monotonic()
                got = sum(w.poses_at(t1).get(r, 0) - w.poses_at(t0).get(r, 0) for r in FAR)
                out["lost_after_s"].append(t_lost - t0)
                out["back_after_s"].append(t1 - t_up)
                out["poses_lost"].append(max(0.0, rate * (t1 - t0) - got))
                say(f"link cut {i + 1}/{runs}: far robots lost after {t_lost - t0:.2f} s, back "
                    f"{t1 - t_up:.2f} s after restore")
        finally:
            if watcher is not None:
                watcher.stop()
            for room in rooms:
                room.stop(timeout=20.0)
    return out
