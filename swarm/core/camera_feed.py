"""Camera frames over zenoh: a ``Frame`` and ``ZenohCamera``, the port that takes them from
CameraFrame messages on one key (a simulated robot's upward camera, the sim's overhead camera, a
remote camera's stream), keeping only the newest: a consumer that falls behind skips frames
rather than working in the past.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import zenoh

from swarm.core.errors import SchemaError
from swarm.core.mailbox import Mailbox
from swarm.core.runtime import BadInput
from swarm.core.schema import decode
from swarm.core.sim_messages import CameraFrame


@dataclass(frozen=True)
class Frame:
    """One camera frame; ``t_ns`` is its capture (exposure) time, ns since the Unix epoch."""

    image: npt.NDArray[np.uint8]
    t_ns: int
    seq: int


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
