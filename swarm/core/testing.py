"""What the test tiers and the benchmarks share: waiting on conditions, free ports, loopback zenoh
configs, real ``swarm`` child processes and sample recorders. One copy, used by tests and benches.

No sleeps as synchronisation: ``wait_until`` polls a condition until a deadline and raises
``WaitTimeout`` (a failed test, a failed benchmark step) saying what it waited for. Children are
real ``python -m swarm ...`` processes with their output in a log file, to print when a test fails.
zenoh configs keep traffic on loopback with scouting off (docs/zenoh-facts.md).
"""

from __future__ import annotations

import bisect
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Generic, Literal, TypeVar

import zenoh

from swarm.core.errors import KeyExprError, WaitTimeout
from swarm.core.geometry import Pose2, interpolate_pose
from swarm.core.keys import Keys
from swarm.core.schema import Schema, decode
from swarm.core.session import RECONNECT
from swarm.core.sim_messages import Truth

T = TypeVar("T")
S = TypeVar("S", bound=Schema)
ROOT = Path(__file__).resolve().parents[2]  # the repository (children run from here)


def wait_until(predicate: Callable[[], T], timeout: float, what: str, interval: float = 0.05) -> T:
    """Poll ``predicate`` until it returns a truthy value, and return that value.

    Raises ``WaitTimeout`` naming ``what`` when ``timeout`` seconds pass first.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise WaitTimeout(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)  # the polling period, not a synchronisation


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now, for a child process to listen on.

    The OS picks it (port 0); in-process listeners should bind port 0 themselves instead.
    """
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def listening(port: int, host: str = "127.0.0.1") -> bool:
    """True when something accepts TCP connections on ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=0.1):
            return True
    except OSError:
        return False


class FakeClock:
    """A clock that moves only when told: ``clock()`` in seconds (a monotonic clock), ``clock.ns()``
    in ns (a wall clock), the same instant; inject both to make time-outs deterministic."""

    def __init__(self, start: float = 1_000.0) -> None:
        self.t = start

    def __call__(self) -> float:
        return self.t

    def ns(self) -> int:
        return round(self.t * 1e9)

    def advance(self, seconds: float) -> None:
        self.t += seconds


# ------------------------------------------------------------------ zenoh on loopback

def loopback_config(*, mode: Literal["client", "peer"] = "client", connect: Sequence[str] = (),
                    listen: Sequence[str] = ()) -> dict[str, Any]:
    """A zenoh config document: the given endpoints only, scouting off, reconnecting quickly."""
    return {"mode": mode, "connect": {"endpoints": list(connect), "retry": RECONNECT},
            "listen": {"endpoints": list(listen)},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}


def client_config(endpoint: str) -> zenoh.Config:
    """A client's zenoh.Config connecting to ``endpoint`` only."""
    return zenoh.Config.from_json5(json.dumps(loopback_config(connect=[endpoint])))


def open_config(conf: dict[str, Any], timeout: float = 10.0) -> zenoh.Session:
    """A zenoh session of config document ``conf``, retrying while its router starts."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))
        except Exception:  # zenoh raises its own ZError; a client fails at once with no router
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)  # the retry period while the router starts


def open_client(endpoint: str, timeout: float = 10.0) -> zenoh.Session:
    """A zenoh client session to ``endpoint``, retrying while the router starts. Close it."""
    return open_config(loopback_config(connect=[endpoint]), timeout)


def get_json(session: zenoh.Session, selector: str, timeout: float = 2.0, *, every: bool = False) -> list[Any]:
    """The JSON replies to ``selector`` (which should ask ``format=json``); ``every``: from every
    queryable, each reply (not zenoh's default: the nearest complete queryable, replies consolidated)."""
    extra: dict[str, Any] = {"target": zenoh.QueryTarget.ALL, "consolidation": zenoh.ConsolidationMode.NONE} \
        if every else {}
    return [json.loads(r.ok.payload.to_bytes()) for r in session.get(selector, timeout=timeout, **extra)
            if r.ok is not None]


def get_one(session: zenoh.Session, cls: type[S], key: str, timeout: float = 1.0) -> S | None:
    """The first reply to ``key``, decoded as ``cls``; None when nothing answers."""
    for r in session.get(key, timeout=timeout):
        if r.ok is not None:
            return decode(cls, r.ok.payload.to_bytes(), str(r.ok.key_expr))
    return None


def page_request(url: str, token_file: Path | None = None) -> urllib.request.Request:
    """A GET of an observer page's ``url``, logged in as a script (``Authorization: Bearer``) with
    the token in ``token_file`` (``swarm up`` keeps it as ``LOGS/page.token``) when given."""
    req = urllib.request.Request(url)
    if token_file is not None:
        req.add_header("Authorization", f"Bearer {token_file.read_text().strip()}")
    return req


def page_get(url: str, token_file: Path | None = None, *, timeout: float = 3.0) -> bytes:
    """The body of an observer page's ``url`` (see ``page_request``); b"" when it cannot be fetched."""
    try:
        with urllib.request.urlopen(page_request(url, token_file), timeout=timeout) as r:
            return bytes(r.read())
    except OSError:
        return b""


# ------------------------------------------------------------------ real processes

def swarm_command(*args: str) -> list[str]:
    """The command line of ``swarm ARGS`` run by this interpreter."""
    return [sys.executable, "-m", "swarm", *args]


def swarm_cli(*args: str, timeout: float = 20.0, env: dict[str, str] | None = None
              ) -> subprocess.CompletedProcess[str]:
    """Run a short-lived ``swarm`` command and return its result (``env``: more environment variables)."""
    return subprocess.run(swarm_command(*args), capture_output=True, text=True, timeout=timeout, cwd=ROOT,
                          stdin=subprocess.DEVNULL, env=None if env is None else {**os.environ, **env})


class SwarmProcess:
    """A child process, ``swarm ARGS`` unless ``command`` is given, its output in a log file.

    ``prefix`` runs it through a command (``ip netns exec NS``); ``new_session`` puts it in its own
    process group, so Ctrl-C reaches only us and the SIGKILL fallback of ``stop`` reaches its children.
    """

    def __init__(self, args: list[str], log_path: Path, env: dict[str, str] | None = None,
                 prefix: list[str] | None = None, *, command: list[str] | None = None,
                 new_session: bool = False) -> None:
        self.args = args
        self.log_path = log_path
        self.new_session = new_session
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [*(prefix or []), *(command or swarm_command(*args))], stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}, cwd=ROOT,
            start_new_session=new_session,
        )

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 5.0) -> int:
        """Send ``sig`` and wait up to ``timeout`` s, then SIGKILL (its group, with ``new_session``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                if self.new_session:
                    with suppress(ProcessLookupError):
                        os.killpg(self.proc.pid, signal.SIGKILL)
                else:
                    self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


@contextmanager
def running_router(log_dir: Path) -> Iterator[str]:
    """A real ``swarm router`` on a free loopback port, its log in ``log_dir``, stopped on exit;
    yields its endpoint once it listens (for the benches: tests use their ``spawn`` fixture)."""
    port = free_port()
    router = SwarmProcess(["router", "--listen", f"tcp/127.0.0.1:{port}"], log_dir / "router.log")
    try:
        wait_until(lambda: listening(port), 20.0, "the router listening")
        yield f"tcp/127.0.0.1:{port}"
    finally:
        router.stop()


# ------------------------------------------------------------------ recording samples

@dataclass(frozen=True)
class Recorded(Generic[S]):
    """One sample: its key, the robot (or other first id) it names, its decoded value, when it came."""

    key: str
    id: str
    value: S
    received: float  # time.monotonic() on arrival
    received_ns: int  # time.time_ns() on arrival: the clock of the messages' t, for latencies


class SampleRecorder(Generic[S]):
    """Subscribes to ``key_expr`` and keeps every sample, decoded as ``cls`` (a context manager).

    ``id`` is the key's robot id (or its first id) when the key is one of the contract's, else "".
    """

    def __init__(self, session: zenoh.Session, key_expr: str, cls: type[S], *, keys: Keys | None = None) -> None:
        self.keys = keys or Keys()
        self.cls = cls
        self.lock = threading.Lock()
        self.samples: list[Recorded[S]] = []
        self._sub = session.declare_subscriber(key_expr, self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        now, now_ns = time.monotonic(), time.time_ns()
        key = str(sample.key_expr)
        value = decode(self.cls, sample.payload.to_bytes(), key)
        try:
            ids = self.keys.parse(key).ids
            id_ = ids.get("robot") or next(iter(ids.values()), "")
        except KeyExprError:  # a key outside the contract: recorded without an id
            id_ = ""
        with self.lock:
            self.samples.append(Recorded(key, id_, value, now, now_ns))

    def snapshot(self) -> list[Recorded[S]]:
        with self.lock:
            return list(self.samples)

    def values(self, id_: str | None = None) -> list[S]:
        """The decoded values so far (of robot ``id_`` only, if given), in arrival order."""
        return [r.value for r in self.snapshot() if id_ is None or r.id == id_]

    def ids(self) -> set[str]:
        return {r.id for r in self.snapshot()}

    def __len__(self) -> int:
        with self.lock:
            return len(self.samples)

    def close(self) -> None:
        self._sub.undeclare()

    def __enter__(self) -> SampleRecorder[S]:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def truth_at(samples: Sequence[Truth], t: int) -> Pose2 | None:
    """The sim's truth at ``t`` from ``samples`` sorted by time: a sample's own pose at its time, else
    interpolated between the two around ``t``; None outside their span (a busy sim ticks late, so
    the nearest sample can be tens of ms off)."""
    times = [m.t for m in samples]
    i = bisect.bisect_left(times, t)
    if i < len(samples) and times[i] == t:
        m = samples[i]
        return Pose2(m.x, m.y, m.theta)
    if i == 0 or i == len(samples):
        return None
    a, b = samples[i - 1], samples[i]
    return interpolate_pose(Pose2(a.x, a.y, a.theta), a.t, Pose2(b.x, b.y, b.theta), b.t, t)


def children_of(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` now (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def cmdline(pid: int) -> bytes:
    """Process ``pid``'s command line, NUL-separated (b"" once it is gone)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"
