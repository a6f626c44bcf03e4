"""The simulated hardware's messages (additions to the contract, docs/keys-and-messages.md):
``sim/truth``, ``sim/camera`` and ``sim/overhead`` frames, ``sim/wheels``, ``sim/encoders``, ``sim/lighting``.
Same wire rules as ``swarm.core.messages``: msgpack maps with ``t`` in ns since the Unix epoch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

from swarm.core.errors import SchemaError
from swarm.core.schema import ANGLE, COUNT, POS, TIME, Float, Schema, Time, length, within


@dataclass(frozen=True)
class Truth(Schema):
    """``sim/truth/{id}``: ground truth pose of a simulated robot in G."""

    t: Annotated[Time, TIME]
    x: Annotated[float, POS]
    y: Annotated[float, POS]
    theta: Annotated[float, ANGLE]


@dataclass(frozen=True)
class CameraFrame(Schema):
    """``sim/camera/{id}``: one raw camera frame; ``t`` is the exposure instant."""

    MAX_BYTES: ClassVar[int] = 64 * 1024 * 1024
    t: Annotated[Time, TIME]
    seq: Annotated[int, COUNT]
    width: Annotated[int, within(1, 16384)]
    height: Annotated[int, within(1, 16384)]
    encoding: Literal["mono8", "bgr8"]
    data: bytes

    def check(self, key: str) -> None:
        channels = 1 if self.encoding == "mono8" else 3
        if len(self.data) != self.width * self.height * channels:
            raise SchemaError(
                key, "data", f"<{len(self.data)} bytes>",
                f"must hold {self.width}x{self.height}x{channels} bytes for {self.encoding}",
            )


@dataclass(frozen=True)
class WheelCommand(Schema):
    """``sim/wheels/{id}``: wheel surface speeds (m/s) the motor controller should hold."""

    t: Annotated[Time, TIME]
    left: Annotated[float, within(-10.0, 10.0)]
    right: Annotated[float, within(-10.0, 10.0)]


@dataclass(frozen=True)
class Encoders(Schema):
    """``sim/encoders/{id}``: cumulative distance rolled by each wheel (m) since power-up."""

    t: Annotated[Time, TIME]
    left: Float
    right: Float


@dataclass(frozen=True)
class SimLighting(Schema):
    """``sim/lighting``: the simulated ceiling's lighting configuration (C1..C8, swarm.sim.ceilings)."""

    t: Annotated[Time, TIME]
    lighting: Annotated[str, length(8)]
    description: Annotated[str, length(256)] = ""
