"""Starts daemons as child processes, restarts them with backoff, and stops them cleanly.

Children are separate processes started with ``subprocess`` (never ``fork`` after zenoh is
open: docs/zenoh-facts.md), each in its own session so a terminal's Ctrl-C reaches only the
supervisor, which then stops them in order: everything but the routers first, then the routers.
Each child's output goes to its own log file and, prefixed with its name, to the console; the
supervisor's own reports (exits, restarts, crash loops, frozen children) go to ``supervisor.log``. A
child that exits on its own is restarted after 1, 2, 4 ... 30 s; one that fails ``crash_limit``
times within ``crash_window`` s is reported as a crash loop and left down.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Literal

from swarm.core.runtime import HOST_ENV, SUPERVISOR_ENV

Restart = Literal["on-failure", "always", "never"]


DEFAULT_IDS = {"router": "main", "sim": "sim"}  # the ids these daemons take when none is given


@dataclass(frozen=True)
class ChildSpec:
    name: str  # e.g. "robot r1"
    argv: list[str]
    is_router: bool = False
    stop_wave: int = 0  # stopped in waves, lowest first: devices, then the world they use, then routers
    role: str = ""  # its liveliness role (robot, navigator, observer, sim, router); default: from the name
    id: str = ""  # its id; default: from the name ("robot r1" -> r1), or the role's default id

    @property
    def identity(self) -> tuple[str, str]:
        """(role, id) of the daemon, as in its liveliness token ``alive/{role}/{id}``."""
        role, _, rest = self.name.partition(" ")
        role = self.role or role
        return role, self.id or rest or DEFAULT_IDS.get(role, role)


@dataclass
class Child:
    spec: ChildSpec
    log_path: Path
    proc: subprocess.Popen[str] | None = None
    started_at: float = 0.0
    restarts: int = 0
    failures: list[float] = field(default_factory=list)
    next_start: float = 0.0
    state: str = "new"  # new, running, backoff, failed, exited, stopped
    last_exit: int | None = None
    reader: threading.Thread | None = None
    log_dropped: int = 0  # its output lines its log could not take (a full disk): drained, counted, said


class Supervisor:
    def __init__(
        self, specs: list[ChildSpec], *, log_dir: Path, restart: Restart = "on-failure",
        console: IO[str] | None = sys.stdout, crash_limit: int = 5, crash_window: float = 60.0,
        host: str | None = None,
    ) -> None:
        self.host = host  # given to the children as $SWARM_HOST: where they say they run
        self.log_dir = log_dir
        self.restart = restart
        self.console = console
        self.crash_limit = crash_limit
        self.crash_window = crash_window
        self._console_lock = threading.Lock()
        log_dir.mkdir(parents=True, exist_ok=True)
        self.children = [Child(s, log_dir / (s.name.replace(" ", "-") + ".log")) for s in specs]

    def say(self, text: str) -> None:
        """Report an event: on the console, and always in the log folder's supervisor.log."""
        with self._console_lock:
            try:
                with open(self.log_dir / "supervisor.log", "a") as log:
                    log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {text}\n")
            except OSError:
                pass  # the console still gets it
            if self.console is not None:
                print(f"{'swarm up':>14} | {text}", file=self.console, flush=True)

    def start(self, child: Child) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1", **{SUPERVISOR_ENV: str(os.getpid())})
        if self.host:
            env[HOST_ENV] = self.host
        log = open(child.log_path, "a", buffering=1)  # noqa: SIM115 - owned by the reader thread
        proc = subprocess.Popen(
            child.spec.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            text=True, bufsize=1, env=env, start_new_session=True,
        )
        child.proc = proc
        child.started_at = time.monotonic()
        child.state = "running"
        child.reader = threading.Thread(target=self._pump, args=(child, proc, log), daemon=True)
        child.reader.start()

    def _pump(self, child: Child, proc: subprocess.Popen[str], log: IO[str]) -> None:
        """Copy the child's output to its log (and the console) until it closes its end. A line the
        log cannot take (a full disk, an I/O error) is dropped and counted, never waited on: the
        pipe keeps draining, or the child would block in its next log call with its liveliness
        token still alive, hung unseen."""
        assert proc.stdout is not None  # we asked for a pipe
        name = child.spec.name
        failing: str | None = None  # why the log refuses lines, while it does
        with contextlib.suppress(OSError), log, proc.stdout:  # (closing a log whose buffer cannot be written)
            for line in proc.stdout:
                try:
                    log.write(line)
                    log.flush()
                    if failing is not None:
                        self.say(f"{name}: its log takes lines again ({child.log_dropped} dropped in all)")
                        failing = None
                except OSError as exc:
                    child.log_dropped += 1
                    if failing is None:
                        failing = exc.strerror or type(exc).__name__
                        self.say(f"{name}: its log {child.log_path} cannot be written ({failing}): dropping "
                                 "its lines and counting them (swarm ps shows how many)")
                if self.console is not None:
                    with self._console_lock, contextlib.suppress(OSError, ValueError):
                        self.console.write(f"{name:>14} | {line}")
                        self.console.flush()

    def start_all(self) -> None:
        for child in self.children:
            self.start(child)

    def poll(self) -> None:
        """Notice exits and restart what should be restarted; call this periodically."""
        now = time.monotonic()
        for child in self.children:
            if child.state == "running" and child.proc is not None:
                code = child.proc.poll()
                if code is None:
                    continue
                child.last_exit = code
                failed = code != 0
                if (self.restart == "never") or (self.restart == "on-failure" and not failed):
                    child.state = "exited"
                    self.say(f"{child.spec.name} exited with code {code}; not restarting (log: {child.log_path})")
                    continue
                child.failures = [t for t in child.failures if now - t < self.crash_window] + [now]
                if len(child.failures) >= self.crash_limit:
                    child.state = "failed"
                    self.say(f"{child.spec.name}: crash loop, {len(child.failures)} exits in "
                             f"{self.crash_window:.0f} s; left down (log: {child.log_path})")
                    continue
                delay = min(30.0, 2.0 ** (len(child.failures) - 1))
                child.state = "backoff"
                child.next_start = now + delay
                self.say(f"{child.spec.name} exited with code {code}; restarting in {delay:.0f} s "
                         f"(log: {child.log_path})")
            elif child.state == "backoff" and now >= child.next_start:
                child.restarts += 1
                self.start(child)

    def running(self, name: str) -> bool:
        return any(c.spec.name == name and c.state == "running" for c in self.children)

    def stop_all(self, timeout: float = 4.0) -> bool:
        """SIGTERM wave by wave (``stop_wave``; routers last); SIGKILL what is left at the deadline.

        True if every child exited 0."""
        deadline = time.monotonic() + timeout
        clean = True
        waves = sorted({c.spec.stop_wave if not c.spec.is_router else 1 << 30 for c in self.children})
        groups = [[c for c in self.children if (c.spec.stop_wave if not c.spec.is_router else 1 << 30) == w]
                  for w in waves]
        for i, group in enumerate(groups):
            live = [c for c in group if c.proc is not None and c.proc.poll() is None]
            for c in live:
                assert c.proc is not None
                c.proc.send_signal(signal.SIGTERM)
            # the routers get what the others leave of the budget, at least a quarter of it
            last = i == len(groups) - 1
            group_deadline = deadline if last else time.monotonic() + 0.75 * (deadline - time.monotonic())
            for c in live:
                assert c.proc is not None
                try:
                    code = c.proc.wait(max(0.0, group_deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    self.say(f"{c.spec.name} did not stop in time; killing it")
                    c.proc.kill()
                    code = c.proc.wait()
                c.last_exit = code
                c.state = "stopped"
                if code != 0:
                    clean = False
                    self.say(f"{c.spec.name} exited with code {code} on shutdown (log: {c.log_path})")
        for c in self.children:
            if c.reader is not None:
                c.reader.join(timeout=1.0)
        return clean
