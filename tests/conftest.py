"""Shared test tiers' helpers: free ports, waiting on conditions, real `swarm` processes, zenoh sessions.

No sleeps as synchronisation: ``wait_until`` polls a predicate until a deadline. Processes are
real ``python -m swarm ...`` children; their output goes to a log file that is printed when a
test fails (pytest shows captured output of failing tests only).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest
import zenoh

T = TypeVar("T")
ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(predicate: Callable[[], T], timeout: float, what: str, interval: float = 0.05) -> T:
    """Poll ``predicate`` until it returns a truthy value; fail the test after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


class SwarmProcess:
    """A real `swarm` subcommand in a child process, with its output in a log file."""

    def __init__(self, args: list[str], log_path: Path, env: dict[str, str] | None = None,
                 prefix: list[str] | None = None) -> None:
        """``prefix``: a command that runs it, e.g. ``ip netns exec NS`` (in a network namespace)."""
        self.args = args
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [*(prefix or []), sys.executable, "-m", "swarm", *args], stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
            cwd=ROOT,
        )

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 5.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Callable[..., SwarmProcess]]:
    """Start `swarm ...` processes; all are stopped (SIGTERM) and their logs printed at teardown."""
    procs: list[SwarmProcess] = []

    def start(*args: str, name: str | None = None) -> SwarmProcess:
        label = name or args[0]
        p = SwarmProcess(list(args), tmp_path / f"{len(procs):02d}-{label}.log")
        procs.append(p)
        return p

    yield start
    for p in reversed(procs):
        p.stop()
    for p in procs:
        print(f"===== swarm {' '.join(p.args)} (exit {p.proc.returncode})\n{p.output()[-4000:]}")


def client_config(endpoint: str) -> zenoh.Config:
    from swarm.session import RECONNECT

    return zenoh.Config.from_json5(json.dumps({
        "mode": "client", "connect": {"endpoints": [endpoint], "retry": RECONNECT}, "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }))


def open_client(endpoint: str, timeout: float = 10.0) -> zenoh.Session:
    """A zenoh client session to ``endpoint``, retrying while the router starts."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(client_config(endpoint))
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def swarm_cli(*args: str, timeout: float = 20.0) -> subprocess.CompletedProcess[str]:
    """Run a short-lived `swarm` command and return its result."""
    return subprocess.run([sys.executable, "-m", "swarm", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, stdin=subprocess.DEVNULL)


def get_json(session: zenoh.Session, selector: str, timeout: float = 2.0) -> list[Any]:
    """The JSON replies to ``selector`` (which should ask ``format=json``)."""
    out = []
    for r in session.get(selector, timeout=timeout):
        if r.ok is not None:
            out.append(json.loads(r.ok.payload.to_bytes()))
    return out
