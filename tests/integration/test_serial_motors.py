"""The real driver (robot.serial_motors) against the simulated controller firmware on real transports.

A pseudo-terminal pair (os.openpty) is the serial cable: the fake controller runs the firmware
state machine on the master side, on a thread, and the driver opens the slave through a symlink
(as it would /dev/serial/by-id/...), so a pulled cable (the pty closed, the link gone) and one put
back (a new pty behind the same link) look as they do with a USB adapter. Faults are injected
on the fake's side: corrupted bytes, garbage, silence, slow replies. The TCP server the sim uses
(socket://127.0.0.1:PORT) is tested the same way (test_serial_motors_tcp). Watchdog stop times are
measured and printed.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import threading
import time
import tty
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from robot.motor_controller_sim import MotorControllerDevice
from robot.serial_motors import SerialMotorController
from swarm.core.testing import ROOT, wait_until

FAST = {"period": 0.02, "reply_timeout": 0.08, "slow_reply": 0.03, "backoff_min": 0.02, "backoff_max": 0.2}


class WheelLog:
    """Thread-safe record of what the firmware drives its motors with, stamped on arrival."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.entries: list[tuple[float, float, float]] = []

    def __call__(self, left: float, right: float) -> None:
        with self._lock:
            self.entries.append((time.monotonic(), left, right))

    def first_moving_after(self, t: float) -> float | None:
        with self._lock:
            return next((s for s, left, right in self.entries if s >= t and (left or right)), None)

    def first_stop_after(self, t: float) -> float | None:
        with self._lock:
            return next((s for s, left, right in self.entries if s >= t and left == right == 0.0), None)


class PtyController:
    """The simulated firmware on the master side of a real pty pair, reached through ``link``."""

    def __init__(self, tmp_path: Path, *, timeout: float = 0.3, seed: int = 0) -> None:
        self.link = tmp_path / "ttyMOTOR0"
        self.wheels = WheelLog()
        self.device = MotorControllerDevice(timeout=timeout, on_wheels=self.wheels)
        self.rng = np.random.default_rng(seed)
        self.delay = 0.0  # s each reply is held back
        self.silent = False  # replies dropped (a broken TX wire)
        self.corrupt_replies = 0  # flip a random byte in every Nth reply write
        self.corrupt_requests = 0  # flip a random byte in every Nth chunk received
        self.garbage_every = 0  # send random bytes before every Nth reply
        self._writes = 0
        self._reads = 0
        self._queue: list[tuple[float, bytes]] = []
        self._lock = threading.Lock()
        self._fds: tuple[int, int] | None = None
        self._stop = threading.Event()
        self.plug()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @property
    def path(self) -> str:
        return str(self.link)

    def plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        tmp = self.link.with_suffix(".new")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(os.ttyname(slave))
        with self._lock:
            self._fds = (master, slave)
            os.replace(tmp, self.link)

    def pull(self) -> None:
        with self._lock:
            fds, self._fds = self._fds, None
            self.link.unlink(missing_ok=True)
            self._queue.clear()
        if fds is not None:
            for fd in fds:
                os.close(fd)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.pull()

    def _mangle(self, data: bytes, every: int, count: int) -> bytes:
        if every and count % every == 0 and data:
            i = int(self.rng.integers(0, len(data)))
            return data[:i] + bytes([data[i] ^ 0x5A]) + data[i + 1:]
        return data

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                now = time.monotonic()
                if self._fds is None:
                    self.device.poll(now)
                else:
                    self._serve(self._fds[0], now)
            time.sleep(0.001)  # let pull()/plug() take the lock

    def _serve(self, master: int, now: float) -> None:
        ready, _, _ = select.select([master], [], [], 0.004)
        data = b""
        if ready:
            try:
                data = os.read(master, 4096)
            except OSError:  # no slave open: nothing to read
                data = b""
        now = time.monotonic()
        if data:
            self._reads += 1
            data = self._mangle(data, self.corrupt_requests, self._reads)
        replies = self.device.feed(data, now)
        if replies and not self.silent:
            self._writes += 1
            if self.garbage_every and self._writes % self.garbage_every == 0:
                replies = self.rng.integers(0, 256, 12, dtype=np.uint8).tobytes() + replies
            self._queue.append((now + self.delay, self._mangle(replies, self.corrupt_replies, self._writes)))
        due = [q for q in self._queue if q[0] <= now]
        self._queue = [q for q in self._queue if q[0] > now]
        for _, chunk in due:
            os.write(master, chunk)


@pytest.fixture
def fake(tmp_path: Path) -> Iterator[PtyController]:
    ctl = PtyController(tmp_path)
    yield ctl
    ctl.close()


def driver(made: list[SerialMotorController], url: str, **kw: float) -> SerialMotorController:
    d = SerialMotorController(url, **{**FAST, **kw})  # type: ignore[arg-type]
    made.append(d)
    return d


def fresh_reading_after(d: SerialMotorController, t_ns: int, timeout: float = 2.0) -> None:
    wait_until(lambda: (r := d.read_encoders()) is not None and r.t_ns > t_ns, timeout, "a fresh encoder reading")


def test_normal_operation(fake: PtyController, drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, fake.path, command_timeout=10.0)
    d.set_wheel_speeds(0.10, 0.05)
    wait_until(lambda: fake.device.wheels == (0.10, 0.05), 2.0, "the wheels commanded")
    wait_until(lambda: (r := d.read_encoders()) is not None and r.left > 0.005, 2.0, "the wheels turning")
    reading = d.read_encoders()
    assert reading is not None
    assert reading.left == pytest.approx(2 * reading.right, rel=0.05)
    assert abs(reading.t_ns - time.time_ns()) < 0.1e9  # mapped to the host's epoch
    wait_until(lambda: d.status is not None, 2.0, "a status reply")
    status = d.link_status()
    assert status["connected"] and status["protocol"] == 1 and status["watchdog_ms"] == 300
    d.stop()
    wait_until(lambda: fake.device.wheels == (0.0, 0.0), 1.0, "the wheels stopped")
    c = d.counters()
    assert c["timeouts"] == 0 and c["rx_crc"] == 0 and c["disconnects"] == 0 and c["connects"] == 1


def test_corrupted_and_garbage_bytes_both_ways(fake: PtyController, drivers: list[SerialMotorController]) -> None:
    fake.corrupt_replies = 4
    fake.corrupt_requests = 5
    fake.garbage_every = 3
    # status asked often, at a period unlike the corruption's: a periodic corruption of every 4th
    # reply must not keep hitting the status replies that carry the controller's own counts
    d = driver(drivers, fake.path, command_timeout=10.0, status_period=0.13)
    d.set_wheel_speeds(0.05, 0.05)
    wait_until(lambda: (r := d.read_encoders()) is not None and r.left > 0.02, 5.0, "encoders despite the noise")
    wait_until(lambda: d.counters().get("device_crc_errors", 0) > 0, 10.0, "the controller's own CRC count")
    c = d.counters()
    rejected = sum(c[f"rx_{k}"] for k in ("crc", "partial", "bad_length", "bad_version", "unknown_type"))
    assert rejected > 0 and c["rx_garbage_bytes"] > 0
    assert c["timeouts"] > 0  # requests whose replies were mangled
    assert c["disconnects"] == 0 and d.connected
    assert fake.device.wheels == (0.05, 0.05)


def test_pulled_cable_is_survived_and_the_controller_stops_on_its_own(
        fake: PtyController, drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, fake.path, command_timeout=30.0)
    d.set_wheel_speeds(0.08, 0.08)
    wait_until(lambda: fake.device.wheels == (0.08, 0.08), 2.0, "the wheels commanded")
    before = d.read_encoders()
    assert before is not None
    t_pull = time.monotonic()
    fake.pull()
    wait_until(lambda: fake.wheels.first_stop_after(t_pull), 1.0, "the firmware's watchdog stop")
    stop_s = (fake.wheels.first_stop_after(t_pull) or 0.0) - t_pull
    print(f"\nwatchdog stop after a pulled cable: {stop_s * 1e3:.0f} ms")
    assert stop_s < 0.5
    wait_until(lambda: not d.connected and d.counters()["disconnects"] >= 1, 2.0, "the driver noticing")
    wait_until(lambda: d.counters()["open_failures"] >= 2, 2.0, "reopening attempts with backoff")
    fake.plug()
    wait_until(lambda: d.connected and d.counters()["reconnects"] >= 1, 3.0, "the driver reconnecting")
    fresh_reading_after(d, before.t_ns)
    wait_until(lambda: fake.device.wheels == (0.08, 0.08), 2.0, "the still-fresh command applied again")
    assert d.counters()["watchdog_stops"] >= 1  # the flag the controller reported after the gap


def test_silent_controller_then_back(fake: PtyController, drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, fake.path, silence_timeout=0.3)
    fresh_reading_after(d, 0)
    fake.silent = True
    wait_until(lambda: d.counters()["silences"] >= 1, 2.0, "silence noticed")
    assert d.counters()["timeouts"] > 0
    last = d.read_encoders()
    assert last is not None
    fake.silent = False
    fresh_reading_after(d, last.t_ns)
    assert d.connected


def test_slow_and_late_replies(fake: PtyController, drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, fake.path, reply_timeout=0.15, slow_reply=0.03, silence_timeout=5.0)
    fresh_reading_after(d, 0)
    fake.delay = 0.06
    wait_until(lambda: d.counters()["slow_replies"] >= 5, 2.0, "slow replies counted")
    last = d.read_encoders()
    assert last is not None
    fresh_reading_after(d, last.t_ns)  # slow but within the timeout: still used
    fake.delay = 0.3
    wait_until(lambda: d.counters()["late_replies"] >= 3, 3.0, "late replies counted")
    assert d.counters()["timeouts"] >= 3
    fake.delay = 0.0
    last = d.read_encoders()
    assert last is not None
    fresh_reading_after(d, last.t_ns)
    assert d.counters()["disconnects"] == 0


def test_driver_stops_the_wheels_when_commands_stop(fake: PtyController, drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, fake.path, command_timeout=0.3)
    fresh_reading_after(d, 0)
    t_cmd = time.monotonic()
    d.set_wheel_speeds(0.05, 0.05)
    wait_until(lambda: fake.wheels.first_moving_after(t_cmd), 1.0, "the wheels commanded")
    moving = fake.wheels.first_moving_after(t_cmd) or 0.0
    wait_until(lambda: fake.wheels.first_stop_after(moving), 1.0, "the driver's own stop")
    stop_s = (fake.wheels.first_stop_after(moving) or 0.0) - t_cmd
    print(f"\nstop after the last set_wheel_speeds (command_timeout 0.3 s): {stop_s * 1e3:.0f} ms")
    assert 0.3 <= stop_s < 0.5
    assert d.counters()["command_timeouts"] == 1
    assert fake.device.watchdog_trips == 0  # the driver stopped them, not the firmware


def test_close_stops_the_wheels_at_once(fake: PtyController, drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, fake.path, command_timeout=10.0)
    d.set_wheel_speeds(0.05, -0.05)
    wait_until(lambda: fake.device.wheels == (0.05, -0.05), 1.0, "the wheels commanded")
    t0 = time.monotonic()
    d.close()
    stop = fake.wheels.first_stop_after(t0)
    assert stop is not None
    print(f"\nstop on close(): {(stop - t0) * 1e3:.1f} ms")
    assert stop - t0 < 0.1


CHILD = """
import sys, time
from robot.serial_motors import SerialMotorController
d = SerialMotorController(sys.argv[1], period=0.05, command_timeout=5.0)
while True:  # a daemon commanding at its control rate
    d.set_wheel_speeds(0.1, 0.1)
    time.sleep(0.1)
"""


def kill_commander_and_time_the_stop(url: str, wheels: WheelLog, current: object) -> float:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, url], cwd=ROOT, stdin=subprocess.DEVNULL)
    try:
        wait_until(lambda: current() == (0.1, 0.1), 10.0, "the child driving the wheels")  # type: ignore[operator]
        t_kill = time.monotonic()
        os.kill(proc.pid, signal.SIGKILL)
        wait_until(lambda: wheels.first_stop_after(t_kill), 2.0, "the firmware's watchdog stop")
        return (wheels.first_stop_after(t_kill) or 0.0) - t_kill
    finally:
        proc.kill()
        proc.wait(5.0)


def test_watchdog_stops_the_wheels_when_the_driver_is_killed(fake: PtyController) -> None:
    stop_s = kill_commander_and_time_the_stop(fake.path, fake.wheels, lambda: fake.device.wheels)
    print(f"\nwatchdog stop after SIGKILL of the driver (pty): {stop_s * 1e3:.0f} ms")
    assert stop_s < 0.5
    assert fake.device.watchdog_trips == 1
