"""Fault-recovery benchmark (issue 8, "Measure"): recovery times for each fault, poses lost during
each, and the cost of security.

Starts its own ``swarm up`` on a free loopback port (``--robots`` simulated robots, the observer) and
injects each fault ``--runs`` times (default 3), polling conditions with deadlines:

- ``robot SIGKILL``: time to the supervisor's restart (a new pid in ``host/{host}/status``) and to
  the robot's global pose served fresh again (``swarm/state`` age < 0.5 s, captured after the kill);
  the robot's global poses lost (its normal rate over the outage minus those received);
- ``navigator SIGKILL``: kill to the state whole again (every robot alive, age < 0.5 s), and the
  restarted navigator's first answer to whole (target: 1 s); poses lost, all robots;
- ``observer SIGKILL``: kill to every robot tracked again (``observer/o1/track/*`` captured after it);
- ``router SIGKILL`` (under load: the swarm's own traffic): kill to listening again, listening to every
  robot's global pose received again (target: 1 s), kill to back; poses lost, all robots;
- ``robot SIGSTOP``: stop to frozen in ``host/{host}/status`` (lease 3 s, then 1 s), SIGCONT to fresh
  again; poses lost of that robot;
- ``link cut`` (root and ``ip netns`` only, else skipped saying why): two ``swarm up FILE --host``
  rooms in network namespaces joined by a veth pair; cut to far robots lost (near ones fresh),
  restore to back; far robots' poses lost;
- ``security``: a router and two clients from a rendered deployment, security off and mtls with ACL
  (``swarm certs``), both up at once, measured in alternating rounds: one-way latency of 64 B puts at
  about 1 kHz (median, p95) and throughput of 64 B puts (``CongestionControl.BLOCK``, every sample
  counted); mtls printed as a ratio to off.

Each fault's baseline is the pose rate measured just before it (what "lost" is counted against).
Restarts wait for the supervisor's backoff (1, 2, 4 s for the same daemon's 1st, 2nd, 3rd exit
within a minute): kill-to-back times include it, the other figures do not. Robots are rotated.

    .venv/bin/python bench/chaos.py [--runs 3] [--robots 4] [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from contextlib import suppress
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
import zenoh

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.spine import free_port  # noqa: E402
from swarm.errors import BenchError  # noqa: E402
from swarm.keys import Keys  # noqa: E402
from swarm.messages import HostStatus, PoseGlobal, SwarmState, Track  # noqa: E402
from swarm.schema import decode  # noqa: E402
from swarm.session import RECONNECT  # noqa: E402
from swarm.sim.netlab import FAR, NEAR, NetLab  # noqa: E402

T = TypeVar("T")
KEYS = Keys()
FRESH_S = 0.5  # a pose younger than this in swarm/state is "fresh"
MAX_RUNS = 4  # the supervisor leaves a daemon down after 5 exits in 60 s (a crash loop)


def say(msg: str) -> None:
    print(f"[chaos {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def wait_for(predicate: Callable[[], T], timeout: float, what: str, interval: float = 0.02) -> T:
    """Poll ``predicate`` until it returns a truthy value; BenchError after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise BenchError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(interval)


def open_conf(conf: dict[str, Any], timeout: float = 15.0) -> zenoh.Session:
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def client_conf(endpoint: str) -> dict[str, Any]:
    return {"mode": "client", "connect": {"endpoints": [endpoint], "retry": RECONNECT}, "listen": {"endpoints": []},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}


def listening(port: int, host: str = "127.0.0.1") -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.1):
            return True
    except OSError:
        return False


class Child:
    """A child process in its own process group (so Ctrl-C reaches only us, and a SIGKILL fallback
    reaches its own children too), its output in a log file."""

    def __init__(self, cmd: list[str], log: Path) -> None:
        self.log = log
        log.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(log, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, stdout=self._f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     cwd=ROOT, start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def stop(self, timeout: float = 20.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                say(f"pid {self.proc.pid} did not stop in {timeout:.0f} s; killing its process group")
                with suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._f.close()
        return self.proc.returncode


def swarm_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "swarm", *args]


# ------------------------------------------------------------------ the running swarm and what it serves

class Swarm:
    """One ``swarm up`` on a free port, and a client session recording global poses and tracks."""

    def __init__(self, robots: int, tmp: Path) -> None:
        self.ids = tuple(f"r{i + 1}" for i in range(robots))
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.up = Child(swarm_cmd("up", "--listen", self.endpoint, "--robots", str(robots), "--http", "off",
                                  "--explorer", "none", "--log-dir", str(tmp / "logs"), "--quiet"), tmp / "up.log")
        self.lock = threading.Lock()
        self.poses: dict[str, list[float]] = {r: [] for r in self.ids}  # receive times (monotonic)
        self.pose_t: dict[str, list[int]] = {r: [] for r in self.ids}  # capture times (ns)
        self.tracks: dict[str, list[int]] = {r: [] for r in self.ids}  # track capture times (ns)
        self.session: zenoh.Session | None = None
        self.stopped: set[int] = set()  # pids we SIGSTOPped, to SIGCONT at cleanup

    def open(self) -> None:
        wait_for(lambda: listening(self.port) or self.up.proc.poll() is not None, 30.0, "swarm up's router")
        if self.up.proc.poll() is not None:
            raise BenchError(f"swarm up exited with {self.up.proc.returncode}: {self.up.log.read_text()[-2000:]}")
        self.session = open_conf(client_conf(self.endpoint))
        self.session.declare_subscriber(KEYS.pattern("robot_pose_global"), self._on_pose)
        self.session.declare_subscriber(KEYS.pattern("observer_track"), self._on_track)

    def close(self) -> int:
        for pid in self.stopped:
            with suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
        if self.session is not None:
            self.session.close()
        return self.up.stop()

    def _on_pose(self, s: zenoh.Sample) -> None:
        now = time.monotonic()
        key = str(s.key_expr)
        m = decode(PoseGlobal, s.payload.to_bytes(), key)
        rid = KEYS.parse(key).ids["robot"]
        with self.lock:
            if rid in self.poses:
                self.poses[rid].append(now)
                self.pose_t[rid].append(m.t)

    def _on_track(self, s: zenoh.Sample) -> None:
        key = str(s.key_expr)
        m = decode(Track, s.payload.to_bytes(), key)
        rid = KEYS.parse(key).ids["robot"]
        with self.lock:
            if rid in self.tracks:
                self.tracks[rid].append(m.t)

    def state(self) -> SwarmState | None:
        assert self.session is not None
        for r in self.session.get(KEYS.state(), timeout=1.0):
            if r.ok is not None:
                return decode(SwarmState, r.ok.payload.to_bytes(), KEYS.state())
        return None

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

        return wait_for(running, 5.0, f"{role} {id_} running in host status")

    def fresh(self, st: SwarmState | None, ids: tuple[str, ...], after_ns: int = 0) -> bool:
        return st is not None and all(
            rid in st.robots and st.robots[rid].alive and st.robots[rid].age is not None
            and st.robots[rid].age < FRESH_S and (st.robots[rid].t or 0) > after_ns  # type: ignore[operator]
            for rid in ids)

    def received(self, ids: tuple[str, ...], start: float, end: float) -> int:
        with self.lock:
            return sum(1 for r in ids for t in self.poses[r] if start <= t <= end)

    def baseline(self, seconds: float) -> dict[str, float]:
        """Each robot's global-pose rate (Hz) over the next ``seconds``, the state whole throughout."""
        wait_for(lambda: self.fresh(self.state(), self.ids), 30.0, "the state whole before the fault")
        start = time.monotonic()
        time.sleep(seconds)  # the measurement window, not a synchronisation
        end = time.monotonic()
        return {r: self.received((r,), start, end) / (end - start) for r in self.ids}


def lost(sw: Swarm, rates: dict[str, float], ids: tuple[str, ...], start: float, end: float) -> float:
    expected = sum(rates[r] for r in ids) * (end - start)
    return max(0.0, expected - sw.received(ids, start, end))


# ------------------------------------------------------------------ the faults


def robot_kill(sw: Swarm, rid: str, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    old_pid = sw.pid("robot", rid)
    os.kill(old_pid, signal.SIGKILL)
    t0, t0_ns = time.monotonic(), time.time_ns()
    restarted: float | None = None

    def back() -> bool:
        nonlocal restarted
        if restarted is None:
            c = sw.child("robot", rid)
            if c is not None and c[0] not in (0, old_pid) and c[1] == "running":
                restarted = time.monotonic()
        return sw.fresh(sw.state(), (rid,), after_ns=t0_ns)

    wait_for(back, 20.0, f"{rid} restarted and fresh again")
    t1 = time.monotonic()
    return {"restart_s": (restarted or t1) - t0, "fresh_s": t1 - t0,
            "poses_lost": lost(sw, rates, (rid,), t0, t1), "rate_hz": rates[rid]}


def navigator_kill(sw: Swarm, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    pid = sw.pid("navigator", "n1")
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    wait_for(lambda: sw.state() is None, 5.0, "the navigator gone from swarm/state")
    first: list[float] = []

    def whole() -> bool:
        st = sw.state()
        if st is not None and not first:
            first.append(time.monotonic())
        return sw.fresh(st, sw.ids)

    wait_for(whole, 20.0, "the restarted navigator's state whole")
    t1 = time.monotonic()
    return {"whole_s": t1 - t0, "answer_to_whole_s": t1 - first[0], "kill_to_answer_s": first[0] - t0,
            "poses_lost": lost(sw, rates, sw.ids, t0, t1)}


def observer_kill(sw: Swarm, window: float) -> dict[str, float]:
    sw.baseline(window)
    pid = sw.pid("observer", "o1")
    os.kill(pid, signal.SIGKILL)
    t0, t0_ns = time.monotonic(), time.time_ns()
    restarted: float | None = None

    def tracked() -> bool:
        nonlocal restarted
        if restarted is None:
            c = sw.child("observer", "o1")
            if c is not None and c[0] not in (0, pid) and c[1] == "running":
                restarted = time.monotonic()
        with sw.lock:
            return all(any(t > t0_ns for t in sw.tracks[r][-50:]) for r in sw.ids)

    wait_for(tracked, 60.0, "every robot tracked by the restarted observer", interval=0.05)
    t1 = time.monotonic()
    return {"restart_s": (restarted or t1) - t0, "tracked_s": t1 - t0}


def router_kill(sw: Swarm, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    pid = sw.pid("router", "main")
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    wait_for(lambda: not listening(sw.port), 2.0, "the router gone", interval=0.005)
    wait_for(lambda: listening(sw.port), 20.0, "the router restarted", interval=0.005)
    t_listen = time.monotonic()

    def all_back() -> bool:
        with sw.lock:
            return all(sw.poses[r] and sw.poses[r][-1] > t_listen for r in sw.ids)

    wait_for(all_back, 20.0, "every robot's global pose received again")
    with sw.lock:
        t1 = max(min(t for t in sw.poses[r] if t > t_listen) for r in sw.ids)
    return {"listen_s": t_listen - t0, "clients_back_s": t1 - t_listen, "kill_to_back_s": t1 - t0,
            "poses_lost": lost(sw, rates, sw.ids, t0, t1)}


def robot_stop(sw: Swarm, rid: str, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    pid = sw.pid("robot", rid)
    os.kill(pid, signal.SIGSTOP)
    sw.stopped.add(pid)
    t0 = time.monotonic()
    try:
        wait_for(lambda: (lambda c: c is not None and c[2])(sw.child("robot", rid)), 20.0, f"{rid} reported frozen",
                 interval=0.05)
        t_frozen = time.monotonic()
    finally:
        os.kill(pid, signal.SIGCONT)
        sw.stopped.discard(pid)
    t_cont, t_cont_ns = time.monotonic(), time.time_ns()
    wait_for(lambda: sw.fresh(sw.state(), (rid,), after_ns=t_cont_ns), 20.0, f"{rid} fresh after SIGCONT")
    t1 = time.monotonic()
    return {"frozen_s": t_frozen - t0, "fresh_after_cont_s": t1 - t_cont,
            "poses_lost": lost(sw, rates, (rid,), t0, t1)}


# ------------------------------------------------------------------ link cut between network namespaces

LAB = NetLab(tag=f"{os.getpid() % 100000}", subnet="10.214.0", prefix="cx")


class Watcher:
    """``bench/chaos.py --watch`` run inside room1's namespace: its JSON lines, read on a thread."""

    def __init__(self, tmp: Path) -> None:
        self.proc = subprocess.Popen(
            [*LAB.exec_in("room1"), sys.executable, str(Path(__file__).resolve()), "--watch",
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

    session = open_conf(client_conf(endpoint), timeout=60.0)
    try:
        session.declare_subscriber(KEYS.pattern("robot_pose_global"), on_pose)
        while True:
            robots: dict[str, Any] = {}
            for r in session.get(KEYS.state(), timeout=1.0):
                if r.ok is not None:
                    st = decode(SwarmState, r.ok.payload.to_bytes(), KEYS.state())
                    robots = {rid: {"fresh": e.alive and not e.lost and e.age is not None and e.age < FRESH_S,
                                    "lost": e.lost or not e.alive} for rid, e in st.robots.items()}
                    break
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
        rooms = [Child([*LAB.exec_in(r), *swarm_cmd("up", str(path), "--host", r, "--log-dir",
                                                                 str(tmp / r), "--quiet")], tmp / f"{r}.log")
                 for r in ("room1", "room2")]
        watcher = None
        try:
            watcher = Watcher(tmp)
            w = watcher
            wait_for(lambda: fresh(w.latest(), (*NEAR, *FAR)), 120.0, "all four robots fresh in room1", 0.1)
            for i in range(runs):
                start = time.monotonic()
                time.sleep(window)  # the baseline window for the far robots' pose rate
                end = time.monotonic()
                c0, c1 = w.poses_at(start), w.poses_at(end)
                rate = sum(c1.get(r, 0) - c0.get(r, 0) for r in FAR) / (end - start)
                LAB.set_link(False)
                t0 = time.monotonic()
                try:
                    wait_for(partial(lambda t: far_lost(w.latest(t)), t0), 30.0, "far robots lost, near ones fresh")
                    t_lost = time.monotonic()
                finally:
                    LAB.set_link(True)
                t_up = time.monotonic()
                wait_for(partial(lambda t: fresh(w.latest(t), (*NEAR, *FAR)), t_up), 60.0,
                         "far robots back after restore")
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
                room.stop()
    return out


# ------------------------------------------------------------------ the cost of security


def security_deployment(tmp: Path, mode: str, port: int) -> Path:
    proto = "tls" if mode == "mtls" else "tcp"
    doc: dict[str, Any] = {
        "security": {"mode": mode, "certs": "certs"} if mode == "mtls" else {"mode": "off"},
        "hosts": [{"name": "bench", "address": "127.0.0.1"}],
        "routers": [{"id": "main", "host": "bench", "listen": [f"{proto}/127.0.0.1:{port}"]}],
        "navigators": [{"id": "n1", "host": "bench", "router": "main"}],
        "operators": [{"id": "op", "host": "bench", "router": "main"}],
    }
    folder = tmp / mode
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bench.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def run_cli(*args: str) -> None:
    out = subprocess.run(swarm_cmd(*args), capture_output=True, text=True, timeout=60, cwd=ROOT,
                         stdin=subprocess.DEVNULL)
    if out.returncode != 0:
        raise BenchError(f"swarm {' '.join(args)}: {out.stderr.strip()}")


def read_conf(path: Path) -> dict[str, Any]:
    return dict(json.loads(path.read_text().split("\n", 1)[1]))  # drop the comment line


class SecuredPair:
    """A router (``swarm router`` from the rendered config) and two clients: the operator, which
    may put on ``robot/*/cmd``, and the navigator, which subscribes to it."""

    KEY = "swarm/robot/rbench/cmd"

    def __init__(self, mode: str, tmp: Path) -> None:
        self.mode = mode
        self.port = free_port()
        path = security_deployment(tmp, mode, self.port)
        if mode == "mtls":
            run_cli("certs", str(path), "--out", str(path.parent / "certs"))
        rendered = path.parent / "rendered"
        run_cli("deploy", "render", str(path), "--host", "bench", "--out", str(rendered))
        self.router = Child(swarm_cmd("router", "--id", "main", "--zenoh-config", str(rendered / "router-main.json5")),
                            path.parent / "router.log")
        self.sender: zenoh.Session | None = None
        self.receiver: zenoh.Session | None = None
        wait_for(lambda: listening(self.port) or self.router.proc.poll() is not None, 30.0, f"the {mode} router")
        if self.router.proc.poll() is not None:
            raise BenchError(f"the {mode} router exited: {self.router.log.read_text()[-2000:]}")
        self.sender = open_conf(read_conf(rendered / "operator-op.json5"))
        self.receiver = open_conf(read_conf(rendered / "navigator-n1.json5"))
        self.latencies: list[float] = []
        self.count = 0
        self.last_at = 0.0
        self.recording = "none"
        self.receiver.declare_subscriber(self.KEY, self._on)
        self.pub = self.sender.declare_publisher(self.KEY, congestion_control=zenoh.CongestionControl.BLOCK)

    def _on(self, s: zenoh.Sample) -> None:
        now = time.perf_counter_ns()
        if self.recording == "latency":
            sent = int.from_bytes(s.payload.to_bytes()[:8], "little")
            self.latencies.append((now - sent) * 1e-6)
        else:
            self.count += 1  # one callback at a time per subscriber: no lock needed
            self.last_at = now * 1e-9

    def latency(self, seconds: float) -> list[float]:
        """One-way latency (ms) of 64 B puts at about 1 kHz, sender and receiver in this process."""
        self.latencies = []
        self.recording = "latency"
        wait_for(lambda: self._probe(), 10.0, f"a put through the {self.mode} router")  # the path is up
        self.latencies = []
        pad = bytes(56)
        end = time.monotonic() + seconds
        sent = 0
        while time.monotonic() < end:
            self.pub.put(time.perf_counter_ns().to_bytes(8, "little") + pad)
            sent += 1
            time.sleep(0.001)  # pacing of the probe
        wait_for(lambda: len(self.latencies) >= sent, 5.0, "every latency probe received")
        self.recording = "none"
        return list(self.latencies)

    def _probe(self) -> bool:
        self.pub.put(time.perf_counter_ns().to_bytes(8, "little") + bytes(56))
        time.sleep(0.05)  # pacing of the probe while the path comes up
        return bool(self.latencies)

    def throughput(self, seconds: float) -> tuple[float, int, int]:
        """(msgs/s, sent, received): 64 B puts as fast as one thread can, BLOCK, until all arrive."""
        self.count = 0
        self.recording = "throughput"
        payload = bytes(64)
        start = time.perf_counter()
        end = start + seconds
        sent = 0
        while time.perf_counter() < end:
            for _ in range(100):
                self.pub.put(payload)
            sent += 100
        with suppress(BenchError):  # reported as received < sent
            wait_for(lambda: self.count >= sent, 20.0, f"every put through the {self.mode} router", 0.01)
        self.recording = "none"
        return self.count / (max(self.last_at, end) - start), sent, self.count

    def close(self) -> None:
        for s in (self.sender, self.receiver):
            if s is not None:
                s.close()
        self.router.stop()


def security_cost(rounds: int, lat_s: float, tput_s: float, tmp: Path) -> dict[str, Any]:
    pairs: dict[str, SecuredPair] = {}
    out: dict[str, Any] = {m: {"lat_median_ms": [], "lat_p95_ms": [], "msgs_per_s": [], "sent": 0, "received": 0}
                           for m in ("off", "mtls")}
    try:
        for mode in ("off", "mtls"):
            pairs[mode] = SecuredPair(mode, tmp)
        for i in range(rounds):
            for mode in ("off", "mtls") if i % 2 == 0 else ("mtls", "off"):  # alternate: the machine is noisy
                lat = pairs[mode].latency(lat_s)
                rate, sent, got = pairs[mode].throughput(tput_s)
                o = out[mode]
                o["lat_median_ms"].append(float(np.percentile(lat, 50)))
                o["lat_p95_ms"].append(float(np.percentile(lat, 95)))
                o["msgs_per_s"].append(rate)
                o["sent"] += sent
                o["received"] += got
                say(f"security {mode} round {i + 1}/{rounds}: latency median {o['lat_median_ms'][-1]:.3f} ms, "
                    f"{rate:,.0f} msgs/s ({got}/{sent} received)")
    finally:
        for p in pairs.values():
            p.close()
    return out


# ------------------------------------------------------------------ report


def on_sigterm(*_: Any) -> None:
    raise SystemExit(143)  # so every finally runs: processes stopped, namespaces deleted


def med_max(values: list[float]) -> tuple[float, float]:
    return (statistics.median(values), max(values)) if values else (float("nan"), float("nan"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3, help=f"repetitions of each fault (1..{MAX_RUNS}, default 3)")
    ap.add_argument("--robots", type=int, default=4, help="simulated robots of the swarm (default 4)")
    ap.add_argument("--quick", action="store_true", help="one run each, shorter windows")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    ap.add_argument("--skip", action="append", default=[], choices=["faults", "netns", "security"],
                    help="leave out a section, repeatable")
    ap.add_argument("--watch", help=argparse.SUPPRESS)  # internal: the watcher inside a namespace
    ap.add_argument("--watch-ids", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.watch:
        return watch_main(args.watch, args.watch_ids.split(","))
    if args.quick:
        args.runs = 1
    if not 1 <= args.runs <= MAX_RUNS:
        ap.error(f"--runs must be 1..{MAX_RUNS}: the supervisor leaves a daemon killed 5 times in 60 s down")
    if args.robots < 2:
        ap.error("--robots must be at least 2")
    window = 1.0 if args.quick else 2.0
    signal.signal(signal.SIGTERM, on_sigterm)
    tmp = Path(tempfile.mkdtemp(prefix="bench-chaos-"))
    say(f"logs in {tmp}")
    started = time.monotonic()
    res: dict[str, Any] = {"runs": args.runs, "robots": args.robots, "logs": str(tmp)}
    faults: dict[str, list[dict[str, float]]] = {}
    failures: list[str] = []
    if "faults" not in args.skip:
        sw = Swarm(args.robots, tmp / "swarm")
        try:
            sw.open()
            say(f"swarm up on {sw.endpoint}; waiting for every robot fresh")
            wait_for(lambda: sw.fresh(sw.state(), sw.ids), 90.0, "every robot fresh in swarm/state", 0.2)
            plan: list[tuple[str, Callable[[int], dict[str, float]]]] = [
                ("robot SIGKILL", lambda i: robot_kill(sw, sw.ids[i % len(sw.ids)], window)),
                ("navigator SIGKILL", lambda i: navigator_kill(sw, window)),
                ("observer SIGKILL", lambda i: observer_kill(sw, window)),
                ("router SIGKILL", lambda i: router_kill(sw, window)),
                ("robot SIGSTOP", lambda i: robot_stop(sw, sw.ids[-1 - i % len(sw.ids)], window)),
            ]
            for name, fn in plan:
                for i in range(args.runs):
                    try:
                        fig = fn(i)
                    except BenchError as exc:
                        failures.append(f"{name} run {i + 1}: {exc}")
                        say(f"{name} run {i + 1}: FAILED: {exc}")
                        continue
                    faults.setdefault(name, []).append(fig)
                    say(f"{name} {i + 1}/{args.runs}: " + ", ".join(f"{k} {v:.2f}" for k, v in fig.items()))
        finally:
            code = sw.close()
            if code != 0:
                failures.append(f"swarm up exited {code} on SIGTERM (log {sw.up.log})")
    res["faults"] = None if "faults" in args.skip else faults
    netns: dict[str, Any] = {}
    if "netns" not in args.skip:
        why = LAB.why_not()
        if why is None:
            try:
                netns = link_cut(args.runs, window, tmp / "netns")
            except Exception as exc:  # the other sections still run and report
                failures.append(f"link cut: {type(exc).__name__}: {exc}")
                say(f"link cut FAILED: {exc}")
        else:
            netns = {"skipped": why}
            say(f"link cut skipped: {why}")
    res["link_cut"] = netns
    sec: dict[str, Any] = {}
    if "security" not in args.skip:
        rounds = 1 if args.quick else max(2, args.runs)
        try:
            sec = security_cost(rounds, 1.0 if args.quick else 1.5, 1.5 if args.quick else 2.5, tmp / "security")
        except Exception as exc:  # the figures so far are still reported
            failures.append(f"security: {type(exc).__name__}: {exc}")
            say(f"security FAILED: {exc}")
    res["security"] = sec
    res["failures"] = failures
    res["elapsed_s"] = time.monotonic() - started
    report(res)
    if args.json:
        print(json.dumps(res))
    return 1 if failures else 0


FIGURES: dict[str, list[tuple[str, str, str, str]]] = {  # fault: (key, what, unit, target)
    "robot SIGKILL": [("restart_s", "kill -> restarted (new pid running)", "s", ""),
                      ("fresh_s", "kill -> its global pose fresh (< 0.5 s)", "s", ""),
                      ("poses_lost", "its global poses lost", "", ""),
                      ("rate_hz", "  (its normal global-pose rate)", "Hz", "")],
    "navigator SIGKILL": [("whole_s", "kill -> state whole (every robot fresh)", "s", ""),
                          ("kill_to_answer_s", "kill -> restarted navigator answers", "s", ""),
                          ("answer_to_whole_s", "first answer -> state whole", "s", "< 1 s"),
                          ("poses_lost", "global poses lost (all robots)", "", "")],
    "observer SIGKILL": [("restart_s", "kill -> restarted (new pid running)", "s", ""),
                         ("tracked_s", "kill -> every robot tracked again", "s", "")],
    "router SIGKILL": [("listen_s", "kill -> listening again", "s", ""),
                       ("clients_back_s", "listening -> every robot's pose back", "s", "< 1 s"),
                       ("kill_to_back_s", "kill -> every robot's pose back", "s", ""),
                       ("poses_lost", "global poses lost (all robots)", "", "")],
    "robot SIGSTOP": [("frozen_s", "SIGSTOP -> reported frozen (lease 3 s)", "s", ""),
                      ("fresh_after_cont_s", "SIGCONT -> its pose fresh again", "s", ""),
                      ("poses_lost", "its global poses lost (stop -> fresh)", "", "")],
    "link cut": [("lost_after_s", "cut -> far robots lost (near fresh)", "s", ""),
                 ("back_after_s", "restore -> far robots fresh again", "s", ""),
                 ("poses_lost", "far robots' global poses lost", "", "")],
}


def _fmt(v: float, unit: str) -> str:
    if unit == "s":
        return f"{v:.2f} s"
    if unit == "Hz":
        return f"{v:.1f} Hz"
    return f"{v:.0f}"


def report(res: dict[str, Any]) -> None:
    print(f"chaos benchmark: {res['robots']} robots, {res['runs']} run(s) per fault, "
          f"{res['elapsed_s']:.0f} s in all (median and max over runs)")
    print(f"  {'fault':<18} {'figure':<42} {'median':>9} {'max':>9} {'runs':>4}  target")
    groups: dict[str, dict[str, list[float]]] = {}
    for name, runs in (res["faults"] or {}).items():
        groups[name] = {k: [r[k] for r in runs] for k in runs[0]} if runs else {}
    link = res["link_cut"]
    if link and "skipped" not in link:
        groups["link cut"] = link
    for name, figs in FIGURES.items():
        if name != "link cut" and res["faults"] is None:
            continue
        if name == "link cut" and "skipped" in link:
            print(f"  {name:<18} skipped: {link['skipped']}")
            continue
        if name not in groups or not groups[name]:
            if name != "link cut" or link:
                print(f"  {name:<18} no run completed (see failures)")
            continue
        for i, (key, what, unit, target) in enumerate(figs):
            values = groups[name].get(key, [])
            if not values:
                continue
            m, x = med_max(values)
            verdict = ""
            if target:
                verdict = f"{target}: {'PASS' if x < 1.0 else 'MISS'}"
            print(f"  {name if i == 0 else '':<18} {what:<42} {_fmt(m, unit):>9} {_fmt(x, unit):>9} "
                  f"{len(values):>4}  {verdict}")
    sec = res["security"]
    if sec:
        off, tls = sec["off"], sec["mtls"]
        print(f"  cost of security: router + 2 clients from a rendered deployment, 64 B puts, "
              f"median of {len(off['msgs_per_s'])} alternating round(s)")
        print(f"  {'':<18} {'figure':<24} {'off':>12} {'mtls + ACL':>12} {'ratio':>7}")
        for key, what, fmt in (("lat_median_ms", "one-way latency median", "{:.3f} ms"),
                               ("lat_p95_ms", "one-way latency p95", "{:.3f} ms"),
                               ("msgs_per_s", "throughput (BLOCK)", "{:,.0f}/s")):
            a, b = statistics.median(off[key]), statistics.median(tls[key])
            print(f"  {'':<18} {what:<24} {fmt.format(a):>12} {fmt.format(b):>12} {b / a:>6.2f}x")
        print(f"  {'':<18} {'received / sent':<24} {off['received']:>5}/{off['sent']:<6} "
              f"{tls['received']:>5}/{tls['sent']:<6}")
    for f in res["failures"]:
        print(f"  FAILED: {f}")
    print(f"  logs: {res['logs']}")


if __name__ == "__main__":
    sys.exit(main())
