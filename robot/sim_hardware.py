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


class ZenohCamera:
    """A camera port fed by CameraFrame messages on one zenoh key; keeps the newest ``keep`` frames.

    ``colour``: frames come out (H, W, 3) BGR (a mono frame is repeated), else as sent.
    """

    def __init__(self, *, session: zenoh.Session, key: str, bad_input: BadInput, keep: int = 1,
                 colour: bool = False, what: str = "camera frame") -> None:
        self._key = key
        self._frames: Mailbox[Frame] = Mailbox(keep)
        self._bad = bad_input
        self._colour = colour
        self._what = what
        self._sub = session.declare_subscriber(self._key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            msg = decode(CameraFrame, sample.payload.to_bytes(), self._key)
        except SchemaError as exc:
            self._bad.record(self._what, exc)
            return
        shape = (msg.height, msg.width) if msg.encoding == "mono8" else (msg.height, msg.width, 3)
        image = np.frombuffer(msg.data, dtype=np.uint8).reshape(shape)
        if self._colour and image.ndim == 2:
            image = np.repeat(image[:, :, None], 3, axis=2)
        self._frames.put(Frame(image=image, t_ns=msg.t, seq=msg.seq))

    @property
    def skipped(self) -> int:
        return self._frames.dropped

    def read(self, timeout: float) -> Frame | None:
        return self._frames.get(timeout)

    def close(self) -> None:
        self._sub.undeclare()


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

    def close(self) -> None:
        self._sub.undeclare()
        self._pub.undeclare()
