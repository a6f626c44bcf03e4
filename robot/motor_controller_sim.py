"""The simulated motor microcontroller: the device side of docs/motor-protocol.md.

``MotorControllerDevice`` is the firmware as a pure state machine: ``feed(bytes, now)`` returns
the reply bytes, ``poll(now)`` advances its clock. It holds the commanded wheel speeds and stops
them on its own when no SET_WHEELS, STOP or HEARTBEAT arrived for ``timeout`` seconds (the
heartbeat watchdog), exactly at that deadline in its own time. Encoder values come from a
``read_encoders`` callback (the simulated world's wheels) or, without one, from integrating the
commanded speeds itself.

``MotorControllerServer`` is the thin transport adapter: it serves one device per loopback TCP
port, so the real driver connects with ``socket://127.0.0.1:PORT``. One client per port; a new
connection replaces the previous one (a restarted daemon's old socket may be half-dead).
Callbacks run on the thread that calls ``step()`` (the server's own thread after ``start()``).
"""

from __future__ import annotations

import logging
import math
import selectors
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from robot.motor_protocol import (
    VERSION,
    EncoderReport,
    Flags,
    Frame,
    FrameParser,
    Heartbeat,
    HeartbeatAck,
    ReadEncoders,
    ReadStatus,
    SetWheels,
    StatusReport,
    Stop,
    StopAck,
    WheelsAck,
    encode,
)

WheelsCallback = Callable[[float, float], None]  # (left, right) m/s
EncodersCallback = Callable[[], tuple[float, float]]  # cumulative (left, right) m
FIRMWARE = (1, 0)
DEFAULT_TIMEOUT = 0.3  # s: motors stop within 0.5 s of the last command even with some slack


class MotorControllerDevice:
    """The controller's firmware, pure: bytes and time in, reply bytes out. Times in seconds."""

    def __init__(
        self,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        max_wheel_speed: float = 0.25,
        idle_flush: float = 0.02,
        on_wheels: WheelsCallback | None = None,
        read_encoders: EncodersCallback | None = None,
        firmware: tuple[int, int] = FIRMWARE,
    ) -> None:
        if not timeout > 0:
            raise ValueError(f"timeout must be positive seconds, got {timeout}")
        self.timeout = timeout
        self.max_wheel_speed = max_wheel_speed
        self.idle_flush = idle_flush
        self.on_wheels = on_wheels
        self.read_encoders = read_encoders
        self.firmware = firmware
        self.parser = FrameParser()
        self.left = 0.0  # commanded wheel speeds, m/s
        self.right = 0.0
        self.flags = Flags(0)
        self.watchdog_trips = 0
        self.last_trip: float | None = None  # device time the watchdog last stopped moving motors
        self.last_command: float | None = None  # device time of the last SET_WHEELS, STOP or HEARTBEAT
        self.max_gap = 0.0  # the longest time between two commands, s (the watchdog's margin used)
        self.unexpected = 0  # valid frames a controller does not take (replies)
        self._boot: float | None = None
        self._now: float | None = None
        self._last_rx: float | None = None
        self._enc = [0.0, 0.0]  # own integration when no read_encoders callback

    @property
    def wheels(self) -> tuple[float, float]:
        return (self.left, self.right)

    def poll(self, now: float) -> None:
        """Advance to ``now``: integrate the wheels, trip the watchdog at its deadline."""
        if self._now is None:
            self._boot = self._now = now
            return
        if now <= self._now:
            return
        deadline = None if self.last_command is None else self.last_command + self.timeout
        if deadline is not None and deadline <= now and (self.left or self.right):
            self._integrate(max(deadline, self._now))
            self._set(0.0, 0.0)
            self.flags |= Flags.WATCHDOG_STOPPED
            self.watchdog_trips += 1
            self.last_trip = max(deadline, self._now)
        self._integrate(now)

    def _integrate(self, until: float) -> None:
        if self._now is not None and until > self._now:
            dt = until - self._now
            self._enc[0] += self.left * dt
            self._enc[1] += self.right * dt
            self._now = until

    def _set(self, left: float, right: float) -> None:
        self.left, self.right = left, right
        if left or right:
            self.flags |= Flags.MOVING
        else:
            self.flags &= ~Flags.MOVING
        if self.on_wheels is not None:
            self.on_wheels(left, right)

    def feed(self, data: bytes, now: float) -> bytes:
        """Take bytes received at ``now``; return the replies to send."""
        self.poll(now)
        frames: list[Frame] = []
        if self._last_rx is not None and now - self._last_rx > self.idle_flush and self.parser.pending:
            frames += self.parser.flush()  # the rest of that frame never came
        if data:
            self._last_rx = now
            frames += self.parser.feed(data)
        return b"".join(self._handle(f, now) for f in frames)

    def _commanded(self, now: float) -> None:
        if self.last_command is not None:
            self.max_gap = max(self.max_gap, now - self.last_command)
        self.last_command = now

    def _clamp(self, um_s: int) -> float:
        v = um_s / 1e6
        lim = self.max_wheel_speed
        if abs(v) > lim:
            self.flags |= Flags.CLAMPED
            return math.copysign(lim, v)
        return v

    def _handle(self, frame: Frame, now: float) -> bytes:
        msg = frame.message
        if isinstance(msg, SetWheels):
            self.flags &= ~(Flags.CLAMPED | Flags.WATCHDOG_STOPPED)
            left, right = self._clamp(msg.left_um_s), self._clamp(msg.right_um_s)
            self._commanded(now)
            self._set(left, right)
            return encode(WheelsAck(round(left * 1e6), round(right * 1e6), int(self.flags)), frame.seq)
        if isinstance(msg, Stop):
            self.flags &= ~Flags.WATCHDOG_STOPPED
            self._commanded(now)
            self._set(0.0, 0.0)
            return encode(StopAck(int(self.flags)), frame.seq)
        if isinstance(msg, Heartbeat):
            self._commanded(now)
            if self.on_wheels is not None:
                self.on_wheels(self.left, self.right)  # the motors keep turning: re-assert them
            return encode(HeartbeatAck(int(self.flags)), frame.seq)
        if isinstance(msg, ReadEncoders):
            left, right = self.read_encoders() if self.read_encoders is not None else self._enc
            t_us = round((now - (now if self._boot is None else self._boot)) * 1e6)
            return encode(EncoderReport(t_us, round(left * 1e6), round(right * 1e6)), frame.seq)
        if isinstance(msg, ReadStatus):
            errors = self.parser.errors
            return encode(StatusReport(
                protocol=VERSION, fw_major=self.firmware[0], fw_minor=self.firmware[1], flags=int(self.flags),
                timeout_ms=round(self.timeout * 1000), crc_errors=errors["crc"] & 0xFFFFFFFF,
                frame_errors=(sum(errors.values()) - errors["crc"]) & 0xFFFFFFFF,
                watchdog_trips=self.watchdog_trips & 0xFFFFFFFF,
            ), frame.seq)
        self.unexpected += 1
        return b""


# --- transport: loopback TCP --------------------------------------------------------------------


@dataclass
class ServedController:
    """One device on one port; ``url`` is what the driver opens."""

    name: str
    port: int
    device: MotorControllerDevice
    listener: socket.socket
    client: socket.socket | None = None
    connections: int = 0
    disconnects: int = 0
    replaced: int = 0
    host: str = "127.0.0.1"

    @property
    def url(self) -> str:
        return f"socket://{self.host}:{self.port}"


class MotorControllerServer:
    """Serves simulated motor controllers on loopback TCP ports (``socket://127.0.0.1:PORT``)."""

    def __init__(self, *, host: str = "127.0.0.1", clock: Callable[[], float] = time.monotonic,
                 log: logging.Logger | None = None) -> None:
        self.host = host
        self.clock = clock
        self.log = log or logging.getLogger("robot.motor_controller_sim")
        self.controllers: list[ServedController] = []
        self._sel = selectors.DefaultSelector()
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> MotorControllerServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def serve(
        self,
        port: int = 0,
        *,
        on_wheels: WheelsCallback,
        read_encoders: EncodersCallback | None,
        timeout: float = DEFAULT_TIMEOUT,
        max_wheel_speed: float = 0.25,
        name: str = "",
    ) -> ServedController:
        """Listen on ``port`` (0: a free one) for a driver; the device calls back into the caller."""
        device = MotorControllerDevice(timeout=timeout, max_wheel_speed=max_wheel_speed, on_wheels=on_wheels,
                                       read_encoders=read_encoders)
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((self.host, port))
        except OSError:
            listener.close()
            raise
        listener.listen(1)
        listener.setblocking(False)
        served = ServedController(name or f"controller{len(self.controllers)}", listener.getsockname()[1],
                                  device, listener, host=self.host)
        with self._lock:
            self.controllers.append(served)
            self._sel.register(listener, selectors.EVENT_READ, ("listen", served))
        device.poll(self.clock())
        return served

    def start(self) -> None:
        """Serve on a background thread until ``close()``."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="motor-controller-sim", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.step(0.01)

    def step(self, timeout: float = 0.0) -> None:
        """One pass: accept, read and answer whatever is ready (waiting up to ``timeout`` s), poll watchdogs."""
        with self._lock:
            events = self._sel.select(timeout) if self._sel.get_map() else []
            now = self.clock()
            for key, _ in events:
                kind, served = key.data
                if kind == "listen":
                    self._accept(served)
                else:
                    self._receive(served, now)
            for served in self.controllers:
                served.device.poll(now)

    def _accept(self, served: ServedController) -> None:
        try:
            conn, _ = served.listener.accept()
        except OSError:
            return
        if served.client is not None:
            served.replaced += 1
            self.log.info("%s: a new connection replaces the previous one", served.name)
            self._drop(served)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.settimeout(0.2)  # recv only runs when readable; a send that blocks this long drops the client
        served.client = conn
        served.connections += 1
        self._sel.register(conn, selectors.EVENT_READ, ("client", served))

    def _drop(self, served: ServedController) -> None:
        if served.client is None:
            return
        self._sel.unregister(served.client)
        served.client.close()
        served.client = None

    def _receive(self, served: ServedController, now: float) -> None:
        assert served.client is not None  # registered only while connected
        try:
            data = served.client.recv(4096)
        except OSError:
            data = b""
        if not data:
            served.disconnects += 1
            self.log.info("%s: driver disconnected", served.name)
            self._drop(served)
            return
        replies = served.device.feed(data, now)
        if replies:
            try:
                served.client.sendall(replies)
            except OSError:
                served.disconnects += 1
                self._drop(served)

    def drop_clients(self) -> None:
        """Close every client connection (what a sim restart looks like to the drivers)."""
        with self._lock:
            for served in self.controllers:
                self._drop(served)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
        with self._lock:
            for served in self.controllers:
                self._drop(served)
                self._sel.unregister(served.listener)
                served.listener.close()
            self.controllers.clear()
            self._sel.close()
