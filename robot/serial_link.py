"""The serial link under the motor driver: what it uses of a pyserial port, and opening and closing one.

``open_serial(url, baudrate)`` opens ``serial.serial_for_url(url)``, so ``/dev/ttyUSB0``,
``socket://HOST:PORT`` (the simulator's controllers) and ``loop://`` all work; ``check_url`` says
whether pyserial knows such a URL without opening it; ``close_port`` closes a port, never raising.
"""

from __future__ import annotations

import contextlib
from typing import Protocol

import serial

from swarm.core.errors import ConfigError

LINK_ERRORS = (serial.SerialException, OSError)  # what a port's read or write raises when the link goes


class SerialPort(Protocol):
    """What the driver uses of a pyserial port."""

    timeout: float | None

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def reset_input_buffer(self) -> None: ...

    def close(self) -> None: ...


def check_url(url: str) -> None:
    """Raise ``ConfigError`` unless pyserial can open ``url`` (the port itself is not opened)."""
    try:
        serial.serial_for_url(url, do_not_open=True)
    except (ValueError, serial.SerialException) as exc:
        raise ConfigError(f"motor controller url {url!r}: {exc} (e.g. /dev/ttyUSB0, socket://HOST:PORT, "
                          "loop://)") from None


def open_serial(url: str, baudrate: int) -> SerialPort:
    """The port at ``url``, open: reads wait at most 10 ms, writes 0.2 s."""
    port: SerialPort = serial.serial_for_url(url, baudrate=baudrate, timeout=0.01, write_timeout=0.2)
    return port


def close_port(port: SerialPort) -> None:
    """Close, never raising. pyserial's socket:// close() skips closing its socket when shutdown()
    fails (the peer already gone), leaking it: close that socket too."""
    sock = getattr(port, "_socket", None)
    with contextlib.suppress(serial.SerialException, OSError):
        port.close()
    if sock is not None:
        with contextlib.suppress(OSError):
            sock.close()
