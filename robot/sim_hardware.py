"""The simulator's camera and motor controller, as robot hardware ports over zenoh.

Frames arrive on ``sim/camera/{id}`` and encoder readings on ``sim/encoders/{id}``; wheel speeds
go out on ``sim/wheels/{id}``. Only the newest frame is kept: a robot that falls behind skips
frames rather than localizing in the past.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np
import zenoh

from robot.hardware import EncoderReading, Frame
from swarm.errors import SchemaError
from swarm.keys import Keys
from swarm.mailbox import Mailbox
from swarm.messages import CameraFrame, Encoders, WheelCommand
from swarm.runtime import BadInput, msgpack_publisher
from swarm.schema import decode, encode

log = logging.getLogger("robot.sim_hardware")


class SimCamera:
    def __init__(self, *, session: zenoh.Session, keys: Keys, robot_id: str, bad_input: BadInput) -> None:
        self._key = keys.sim_camera(robot_id)
        self._frames: Mailbox[Frame] = Mailbox(1)
        self._bad = bad_input
        self._sub = session.declare_subscriber(self._key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            msg = decode(CameraFrame, sample.payload.to_bytes(), self._key)
        except SchemaError as exc:
            self._bad.record("camera frame", exc)
            return
        channels = 1 if msg.encoding == "mono8" else 3
        shape = (msg.height, msg.width) if channels == 1 else (msg.height, msg.width, 3)
        image = np.frombuffer(msg.data, dtype=np.uint8).reshape(shape)
        self._frames.put(Frame(image=image, t_ns=msg.t, seq=msg.seq))

    @property
    def skipped(self) -> int:
        return self._frames.dropped

    def read(self, timeout: float) -> Frame | None:
        return self._frames.get(timeout)

    def close(self) -> None:
        self._sub.undeclare()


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

    def close(self) -> None:
        self._sub.undeclare()
        self._pub.undeclare()
