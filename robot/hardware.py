"""The ports a robot's hardware implements: a camera and a motor controller.

The robot daemon only sees these; the simulator's adapters (``robot.sim_hardware``) and real
drivers (OpenCV cameras, a serial motor controller) implement them alike, so nothing in the
robot's pipeline knows whether it is simulated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from swarm.core.camera_feed import Frame


@dataclass(frozen=True)
class EncoderReading:
    """Cumulative distance each wheel has rolled (m) since power-up, at ``t_ns``."""

    t_ns: int
    left: float
    right: float


class Camera(Protocol):
    def read(self, timeout: float) -> Frame | None:
        """The newest frame not yet read, waiting up to ``timeout`` s; None if none came."""
        ...

    def close(self) -> None: ...


class MotorController(Protocol):
    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Hold these wheel surface speeds (m/s) until the next command or the controller's timeout."""
        ...

    def stop(self) -> None: ...

    def read_encoders(self) -> EncoderReading | None:
        """The newest encoder reading, or None if the controller has sent none yet."""
        ...

    def request_encoders(self) -> None:
        """Read the encoders now, not at the next period: a frame waits for the reading that covers
        it (robot.frame_hold). Does nothing where readings simply arrive."""
        ...

    def close(self) -> None: ...
