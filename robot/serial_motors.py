"""The motor controller on a serial link: the ``MotorController`` port over docs/motor-protocol.md.

``SerialMotorController(url)`` opens ``serial.serial_for_url(url)`` (``robot.serial_link``), so
``/dev/ttyUSB0``, ``socket://HOST:PORT`` (the simulator's controllers) and ``loop://`` all work.
One background thread owns the link: every ``period`` it sends the motion frame (SET_WHEELS while
a command is fresh, else STOP until acknowledged, else HEARTBEAT) and READ_ENCODERS, every
``status_period`` READ_STATUS, and it matches replies to requests by sequence number
(``robot.motor_session``).

Safety: a wheel command is repeated for ``command_timeout`` seconds only; when the caller stops
commanding (a hung daemon), the driver itself stops the wheels. When the driver dies, the
controller's own heartbeat watchdog stops them (0.3 s by default).

Nothing on the link raises out of the thread: CRC errors and other bad frames (counted by the
parser), unanswered requests (``timeouts``), slow replies, a port that disappears or a socket
that closes (``disconnects``, then reopened with exponential backoff: ``reconnects``), a
controller that goes silent (``silences``: the port is reopened). ``counters()`` exposes them.

Encoder timestamps: the controller's clock (us since its boot) is mapped to the host's epoch
through the offset of the recent exchange with the shortest round trip (``robot.controller_clock``).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from robot.controller_clock import ControllerClock
from robot.hardware import EncoderReading
from robot.motor_protocol import (
    VERSION,
    EncoderReport,
    Flags,
    Heartbeat,
    HeartbeatAck,
    Message,
    ReadEncoders,
    ReadStatus,
    SetWheels,
    StatusReport,
    Stop,
    StopAck,
    WheelsAck,
)
from robot.motor_session import Clock, MotorSession, Reply, Unmatched
from robot.serial_link import LINK_ERRORS, SerialPort, check_url, close_port, open_serial
from swarm.core.errors import ConfigError

EVENTS = ("connects", "reconnects", "open_failures", "disconnects", "silences", "tx_frames", "timeouts",
          "slow_replies", "late_replies", "unexpected_replies", "command_timeouts", "watchdog_stops", "faults",
          "controller_restarts")


class SerialMotorController:
    """A MotorController on a serial link (wheel speeds m/s, encoders m, time ns since the epoch)."""

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = 115200,
        period: float = 0.05,
        command_timeout: float = 0.5,
        reply_timeout: float = 0.1,
        slow_reply: float = 0.03,
        status_period: float = 1.0,
        silence_timeout: float = 1.0,
        backoff_min: float = 0.05,
        backoff_max: float = 2.0,
        idle_flush: float = 0.05,
        max_wheel_speed: float = 0.5,
        clock: Clock = time.time_ns,
        log: logging.Logger | None = None,
        open_port: Callable[[str, int], SerialPort] = open_serial,
    ) -> None:
        check_url(url)
        for name, value in (("period", period), ("command_timeout", command_timeout),
                            ("reply_timeout", reply_timeout), ("backoff_min", backoff_min)):
            if not value > 0:
                raise ConfigError(f"motor controller {name} must be positive seconds, got {value}")
        self.url = url
        self.baudrate = baudrate
        self.period = period
        self.command_timeout = command_timeout
        self.reply_timeout = reply_timeout
        self.slow_reply = slow_reply
        self.status_period = status_period
        self.silence_timeout = silence_timeout
        self.backoff_min = backoff_min
        self.backoff_max = max(backoff_max, backoff_min)
        self.idle_flush = idle_flush
        self.max_wheel_speed = max_wheel_speed
        self.clock = clock
        self.log = log or logging.getLogger("robot.serial_motors")
        self._open_port = open_port
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._wake = threading.Event()
        self._poll_now = threading.Event()  # a frame waits for a reading: read the encoders at once
        # shared with the caller (under _lock)
        self._command: tuple[float, float] = (0.0, 0.0)
        self._command_at = -math.inf  # monotonic s of the last set_wheel_speeds / stop
        self._latest: EncoderReading | None = None
        self._status: StatusReport | None = None
        self._flags = Flags(0)
        self._connected = False
        self._rtt: float | None = None
        self.events: Counter[str] = Counter({name: 0 for name in EVENTS})
        # owned by the link thread
        self._port: SerialPort | None = None
        self._session = MotorSession(reply_timeout=reply_timeout, idle_flush=idle_flush, clock=clock)
        self._controller_clock = ControllerClock()
        self._need_stop = False  # send STOP (instead of HEARTBEAT) until the controller acknowledges one
        self._sent_moving = False
        self._stale_logged = False
        self._healthy = False  # replies flowing since the last connect; gates the warnings
        self._next_motion = 0.0
        self._next_poll = 0.0
        self._next_status = 0.0
        self._last_reply = 0.0
        self._thread = threading.Thread(target=self._run, name=f"motors {url}", daemon=True)
        self._thread.start()

    # --- the MotorController port ---------------------------------------------------------------

    def set_wheel_speeds(self, left: float, right: float) -> None:
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(f"wheel speeds must be finite m/s, got ({left}, {right})")
        lim = self.max_wheel_speed
        command = (max(-lim, min(lim, left)), max(-lim, min(lim, right)))
        with self._lock:
            changed = command != self._command
            self._command = command
            self._command_at = time.monotonic()
        if changed:  # sent at once; a repeated command only keeps the current one fresh
            self._wake.set()

    def stop(self) -> None:
        self.set_wheel_speeds(0.0, 0.0)

    def read_encoders(self) -> EncoderReading | None:
        with self._lock:
            return self._latest

    def request_encoders(self) -> None:
        """Read the encoders at the link thread's next pass (within its 10 ms read), not the next period."""
        self._poll_now.set()

    def close(self) -> None:
        """Stop the wheels (best effort), end the link thread and close the port. Idempotent."""
        if self._closing.is_set():
            return
        with self._lock:
            self._command = (0.0, 0.0)
        self._closing.set()
        self._wake.set()
        self._thread.join(2.0 + self.reply_timeout)

    # --- what the daemon's status shows -----------------------------------------------------------

    @property
    def connected(self) -> bool:
        with self._lock:
            return self._connected

    @property
    def status(self) -> StatusReport | None:
        """The controller's last status reply."""
        with self._lock:
            return self._status

    def counters(self) -> dict[str, int]:
        """Link events and the parser's reject counts (``rx_*``), plus the controller's own (``device_*``)."""
        with self._lock:
            out = dict(self.events)
            out.update({f"rx_{k}": v for k, v in self._session.parser.stats().items()})
            if self._status is not None:
                out["device_crc_errors"] = self._status.crc_errors
                out["device_frame_errors"] = self._status.frame_errors
                out["device_watchdog_trips"] = self._status.watchdog_trips
        return out

    def link_status(self) -> dict[str, Any]:
        """A JSON-able summary: url, connected, flags, last round trip, counters."""
        with self._lock:
            rtt, flags, st = self._rtt, self._flags, self._status
        return {
            "url": self.url, "connected": self.connected, "rtt_ms": None if rtt is None else round(rtt * 1e3, 3),
            "flags": [f.name for f in Flags if f in flags],
            "firmware": None if st is None else f"{st.fw_major}.{st.fw_minor}",
            "protocol": None if st is None else st.protocol,
            "watchdog_ms": None if st is None else st.timeout_ms,
            "counters": self.counters(),
        }

    # --- the link thread --------------------------------------------------------------------------

    def _count(self, name: str, n: int = 1) -> None:
        with self._lock:
            self.events[name] += n

    def _run(self) -> None:
        backoff = self.backoff_min
        failures = 0
        while not self._closing.is_set():
            if self._port is None:
                if self._connect(failures):
                    failures = 0
                    backoff = self.backoff_min
                else:
                    failures += 1
                    self._closing.wait(backoff)
                    backoff = min(backoff * 2.0, self.backoff_max)
                continue
            try:
                self._cycle()
            except LINK_ERRORS as exc:
                self._lost(f"link lost: {exc}", "disconnects")
                self._closing.wait(backoff)
        self._shutdown()

    def _connect(self, failures: int) -> bool:
        port: SerialPort | None = None
        try:
            port = self._open_port(self.url, self.baudrate)
            port.reset_input_buffer()  # replies to a previous connection's requests
        except (*LINK_ERRORS, ValueError) as exc:
            if port is not None:
                close_port(port)
            self._count("open_failures")
            level = logging.WARNING if failures == 0 else logging.DEBUG
            self.log.log(level, "motor controller %s unreachable (%s); retrying with backoff", self.url, exc)
            return False
        self._port = port
        now = time.monotonic()
        self._session.restart(now)
        self._last_reply = now
        self._next_motion = self._next_poll = self._next_status = now
        self._need_stop = True  # the controller's state after a gap is unknown: stop unless commanded
        with self._lock:
            self._connected = True
            self.events["connects"] += 1
            if self.events["connects"] > 1:
                self.events["reconnects"] += 1
        self.log.debug("motor controller %s: port opened", self.url)
        return True

    def _lost(self, why: str, counter: str) -> None:
        self._count(counter)
        level = logging.WARNING if self._healthy else logging.DEBUG  # one warning per outage
        self._healthy = False
        self.log.log(level, "motor controller %s: %s; reconnecting", self.url, why)
        port, self._port = self._port, None
        with self._lock:
            self._connected = False
        self._session.abandon()
        if port is not None:
            close_port(port)

    def _send(self, message: Message) -> None:
        if self._port is None:
            return
        self._port.write(self._session.request(message, time.monotonic()))
        self._count("tx_frames")

    def _motion_message(self, now: float) -> Message:
        with self._lock:
            (left, right), at = self._command, self._command_at
        moving = bool(left or right)
        if moving and now - at <= self.command_timeout:
            self._stale_logged = False
            self._sent_moving = True
            return SetWheels.from_m_s(left, right)
        if moving:  # the caller stopped commanding: stop the wheels ourselves
            if not self._stale_logged:
                self._stale_logged = True
                self._count("command_timeouts")
                self.log.warning("no wheel command for %.2f s: stopping the motors", self.command_timeout)
            with self._lock:
                if self._command_at == at:
                    self._command = (0.0, 0.0)
        if moving or self._sent_moving or self._flags & Flags.MOVING:
            self._need_stop = True
            self._sent_moving = False
        return Stop() if self._need_stop else Heartbeat()

    def _cycle(self) -> None:
        now = time.monotonic()
        if now >= self._next_status:  # first, so that after a gap it reports the state the gap left
            self._send(ReadStatus())
            self._next_status = now + self.status_period
        if now >= self._next_motion or self._wake.is_set():
            self._wake.clear()
            self._send(self._motion_message(now))
            self._next_motion = now + self.period
        if now >= self._next_poll or self._poll_now.is_set():
            self._poll_now.clear()
            self._send(ReadEncoders())
            self._next_poll = now + self.period
        self._receive()
        self._expire(time.monotonic())

    def _receive(self) -> None:
        port = self._port
        if port is None:
            return
        data = port.read(max(1, port.in_waiting))  # waits up to the port's timeout (10 ms)
        now = time.monotonic()
        for frame in self._session.frames(data, now):
            self._on_reply(self._session.match(frame, now), now)

    def _on_reply(self, reply: Reply | Unmatched, now: float) -> None:
        if isinstance(reply, str):  # it answers no request awaited
            self._count(reply)
            return
        msg, rtt = reply.message, reply.rtt
        self._last_reply = now
        if not self._healthy:
            self._healthy = True
            self.log.info("motor controller %s answering (protocol v%d)", self.url, VERSION)
        if rtt > self.slow_reply:
            self._count("slow_replies")
        with self._lock:
            self._rtt = rtt
        if isinstance(msg, EncoderReport):
            self._on_encoders(msg, reply.request.sent_ns, self.clock())
        elif isinstance(msg, StatusReport):
            with self._lock:
                self._status = msg
            self._on_flags(msg.flags)
        elif isinstance(msg, (WheelsAck, StopAck, HeartbeatAck)):
            if isinstance(msg, StopAck):
                self._need_stop = False
            self._on_flags(msg.flags)

    def _on_flags(self, raw: int) -> None:
        flags = Flags(raw & 0xFF)
        with self._lock:
            before, self._flags = self._flags, flags
        if flags & Flags.WATCHDOG_STOPPED and not before & Flags.WATCHDOG_STOPPED:
            self._count("watchdog_stops")
            self.log.warning("motor controller %s: its heartbeat watchdog stopped the motors", self.url)
        if flags & Flags.FAULT and not before & Flags.FAULT:
            self._count("faults")
            self.log.error("motor controller %s reports a motor fault", self.url)

    def _on_encoders(self, msg: EncoderReport, sent_ns: int, received_ns: int) -> None:
        if self._controller_clock.went_back(msg.t_us):
            self._count("controller_restarts")
            self.log.warning("motor controller %s: its clock went back (restarted?)", self.url)
        t_ns = self._controller_clock.date(msg.t_us, sent_ns, received_ns)
        with self._lock:
            self._latest = EncoderReading(t_ns, msg.left_um / 1e6, msg.right_um / 1e6)

    def _expire(self, now: float) -> None:
        timeouts = self._session.expire(now)
        if timeouts:
            self._count("timeouts", timeouts)
        if now - self._last_reply > self.silence_timeout:
            self._lost(f"no reply for {self.silence_timeout:.1f} s", "silences")

    def _shutdown(self) -> None:
        """On close: send STOP and wait briefly for its ack, then close the port."""
        if self._port is not None:
            try:
                self._need_stop = True
                self._send(Stop())
                deadline = time.monotonic() + self.reply_timeout
                while self._need_stop and time.monotonic() < deadline:
                    self._receive()
            except LINK_ERRORS as exc:
                self.log.warning("motor controller %s: stop on close failed: %s", self.url, exc)
            close_port(self._port)
            self._port = None
        with self._lock:
            self._connected = False
