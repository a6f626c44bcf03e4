"""The simulator's camera and motor controller, as robot hardware ports over zenoh.

Frames arrive on ``sim/camera/{id}`` and encoder readings on ``sim/encoders/{id}``; wheel speeds
go out on ``sim/wheels/{id}``. Only the newest frame is kept: a robot that falls behind skips
frames rather than localizing in the past.
"""

from __future__ import annotations

import logging
import threading
import time

import zenoh

from robot.hardware import EncoderReading
from swarm.core.camera_feed import ZenohCamera
from swarm.core.errors import SchemaError
from swarm.core.keys import Keys
from swarm.core.runtime import BadInput, msgpack_publisher
from swarm.core.schema import decode, encode
from swarm.core.sim_messages import Encoders, WheelCommand

log = logging.getLogger("robot.sim_hardware")


class SimCamera(ZenohCamera):
    """A simulated robot's upward camera: frames rendered by the sim on ``sim/camera/{id}``."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, robot_id: str, bad_input: BadInput) -> None:
        super().__init__(session=session, key=keys.sim_camera(robot_id), bad_input=bad_input)


class SimMotorController:
    def __init__(self, *, session: zenoh.Session, keys: Keys, robot_id: str, bad_input: BadInput) -> None:
        self._enc_key = keys.sim_encoders(robot_id)
        self._pub = msgpack_publisher(session, keys.sim_wheels(robot_id))
        self._latest: EncoderReading | None = None
        self._lock = threading.Lock()
        self._bad = bad_input
        self._sub = session.declare_subscriber(self._enc_key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            msg = decode(Encoders, sample.payload.to_bytes(), self._enc_key)
        except SchemaError as exc:
            self._bad.record("encoder reading", exc)
            return
        with self._lock:
            if self._latest is None or msg.t >= self._latest.t_ns:
                self._latest = EncoderReading(msg.t, msg.left, msg.right)

    def set_wheel_speeds(self, left: float, right: float) -> None:
        self._pub.put(encode(WheelCommand(t=time.time_ns(), left=left, right=right)))

    def stop(self) -> None:
        self.set_wheel_speeds(0.0, 0.0)

    def read_encoders(self) -> EncoderReading | None:
        with self._lock:
            return self._latest

    def request_encoders(self) -> None:
        """Nothing to do: the simulator publishes the encoders every physics tick."""

    def close(self) -> None:
        self._sub.undeclare()
        self._pub.undeclare()
