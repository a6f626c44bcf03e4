"""The real driver (robot.serial_motors) over socket:// against the simulator's TCP controller server
(as ``swarm up`` runs it), and the URLs that need no controller; the pty tests are test_serial_motors."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from robot.motor_controller_sim import MotorControllerServer
from robot.serial_motors import SerialMotorController
from swarm.core.errors import ConfigError
from swarm.core.testing import wait_until
from tests.integration.test_serial_motors import WheelLog, driver, fresh_reading_after, kill_commander_and_time_the_stop


class FakeWheels:
    """What the sim's World would be: wheels integrated by time, behind a lock."""

    def __init__(self) -> None:
        self.log = WheelLog()
        self._lock = threading.Lock()
        self._speeds = (0.0, 0.0)
        self._enc = [0.0, 0.0]
        self._t = time.monotonic()

    def set(self, left: float, right: float) -> None:
        with self._lock:
            self._advance()
            self._speeds = (left, right)
        self.log(left, right)

    def _advance(self) -> None:
        now = time.monotonic()
        self._enc[0] += self._speeds[0] * (now - self._t)
        self._enc[1] += self._speeds[1] * (now - self._t)
        self._t = now

    def read(self) -> tuple[float, float]:
        with self._lock:
            self._advance()
            return (self._enc[0], self._enc[1])

    @property
    def speeds(self) -> tuple[float, float]:
        with self._lock:
            return self._speeds


@pytest.fixture
def server() -> Iterator[MotorControllerServer]:
    with MotorControllerServer() as srv:
        srv.start()
        yield srv


def test_over_tcp_end_to_end(server: MotorControllerServer, drivers: list[SerialMotorController]) -> None:
    world = FakeWheels()
    served = server.serve(0, on_wheels=world.set, read_encoders=world.read, name="r1")
    assert served.url.startswith("socket://127.0.0.1:")
    d = driver(drivers, served.url, command_timeout=10.0)
    d.set_wheel_speeds(0.06, 0.03)
    wait_until(lambda: world.speeds == (0.06, 0.03), 2.0, "the world's wheels commanded")
    wait_until(lambda: (r := d.read_encoders()) is not None and r.left > 0.005, 2.0, "the world's encoders")
    reading = d.read_encoders()
    assert reading is not None and reading.left == pytest.approx(2 * reading.right, rel=0.1)
    # the sim restarts: its connections drop; the driver reconnects by itself
    server.drop_clients()
    wait_until(lambda: d.counters()["reconnects"] >= 1 and d.connected, 3.0, "a reconnect over TCP")
    fresh_reading_after(d, reading.t_ns)
    t0 = time.monotonic()
    d.close()
    assert world.log.first_stop_after(t0) is not None
    assert served.connections >= 2


def test_over_tcp_a_server_gone_and_back_on_the_same_port(drivers: list[SerialMotorController]) -> None:
    world = FakeWheels()
    srv = MotorControllerServer()
    served = srv.serve(0, on_wheels=world.set, read_encoders=world.read)
    port = served.port
    srv.start()
    d = driver(drivers, served.url)
    fresh_reading_after(d, 0)
    srv.close()
    wait_until(lambda: not d.connected, 2.0, "the driver noticing the server gone")
    wait_until(lambda: d.counters()["open_failures"] >= 1, 2.0, "connection refused, retried")
    with MotorControllerServer() as again:
        again.serve(port, on_wheels=world.set, read_encoders=world.read)
        again.start()
        last = d.read_encoders()
        assert last is not None
        fresh_reading_after(d, last.t_ns, timeout=3.0)


def test_over_tcp_watchdog_when_the_driver_is_killed(server: MotorControllerServer) -> None:
    world = FakeWheels()
    served = server.serve(0, on_wheels=world.set, read_encoders=world.read)
    stop_s = kill_commander_and_time_the_stop(served.url, world.log, lambda: world.speeds)
    print(f"\nwatchdog stop after SIGKILL of the driver (TCP): {stop_s * 1e3:.0f} ms")
    assert stop_s < 0.5
    assert served.device.watchdog_trips == 1


def test_loop_url_runs_without_a_controller(drivers: list[SerialMotorController]) -> None:
    d = driver(drivers, "loop://", silence_timeout=0.2)
    d.set_wheel_speeds(0.1, 0.1)
    # its own requests come back: counted as unexpected, never taken for replies
    wait_until(lambda: d.counters()["unexpected_replies"] >= 5, 2.0, "echoed requests counted")
    assert d.read_encoders() is None


def test_bad_url_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="motor controller url 'bogus://x'"):
        SerialMotorController("bogus://x")
