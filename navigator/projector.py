"""The navigator's projector port: what it shows on the ceiling, and three ways to show it.

- ``NoProjector``: the beacon is not the navigator's to switch (painted, or projected by a fixed
  device): a fixed navigator's default.
- ``SimProjector``: ``sim/projector/{id}`` (``Projection``), for the simulator to light the ceiling
  above the navigator's body; the state is repeated every ``repeat`` seconds, so a simulator that
  starts (or restarts) later learns it.
- ``ImageFileProjector``: the full-screen image a real projector displays, written atomically
  (a temporary file, then a rename) to a PNG that a viewer on the projector's screen shows (or a
  framebuffer writer copies): black, with the three disks in ``colour`` at ``brightness``, the image's
  centre the beacon origin M, B's x axis to the right and y up, ``pixels_per_metre`` the
  projector's scale on the ceiling (its throw at the ceiling's height: measure it once).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt
import zenoh

from swarm.core.beacon import BeaconGeometry
from swarm.core.errors import ConfigError
from swarm.core.keys import Keys
from swarm.core.messages import Projection
from swarm.core.runtime import msgpack_publisher
from swarm.core.schema import encode

Colour = tuple[float, float, float]  # red, green, blue, each 0..1
WHITE: Colour = (1.0, 1.0, 1.0)


def luma(colour: Colour) -> float:
    """What a grey camera sees of a colour's light, 0..1 (Rec. 601: 0.299 R + 0.587 G + 0.114 B)."""
    r, g, b = colour
    return 0.299 * r + 0.587 * g + 0.114 * b


@dataclass(frozen=True)
class Shown:
    on: bool
    geometry: BeaconGeometry
    brightness: float
    colour: Colour = WHITE


class Projector(Protocol):
    def show(self, shown: Shown) -> None:
        """Show this from now on."""
        ...

    def refresh(self, now: float) -> None:
        """Called every step (``now``: monotonic s): repeat the state where the medium needs it."""
        ...

    def close(self) -> None: ...


class NoProjector:
    def show(self, shown: Shown) -> None:
        del shown

    def refresh(self, now: float) -> None:
        del now

    def close(self) -> None:
        pass


class SimProjector:
    def __init__(self, *, session: zenoh.Session, keys: Keys, navigator_id: str, repeat: float = 0.5) -> None:
        self._pub = msgpack_publisher(session, keys.sim_projector(navigator_id), block=True)  # an "off" must arrive
        self.repeat = repeat
        self._shown: Shown | None = None
        self._next = 0.0

    def show(self, shown: Shown) -> None:
        self._shown = shown
        self._publish()

    def refresh(self, now: float) -> None:
        if self._shown is not None and now >= self._next:
            self._publish()
            self._next = now + self.repeat

    def _publish(self) -> None:
        s = self._shown
        if s is None:
            return
        g = s.geometry
        self._pub.put(encode(Projection(t=time.time_ns(), on=s.on, a=g.a, b=g.b, r=g.r, brightness=s.brightness,
                                        colour=list(s.colour))))

    def close(self) -> None:
        self._pub.undeclare()


def beacon_image(shown: Shown, width: int, height: int, pixels_per_metre: float) -> npt.NDArray[np.uint8]:
    """The projector's frame (BGR): black, the disks in ``colour`` at ``brightness``, M at the centre.
    Each pixel is lit by the share of it the disk covers (anti-aliased by the exact distance to the
    disk's centre), so a disk's light is its true area whatever its sub-pixel position."""
    image = np.zeros((height, width), np.float32)
    if shown.on:
        r = shown.geometry.r * pixels_per_metre
        for x, y in shown.geometry.points_in_beacon():
            cu, cv = width / 2 - 0.5 + x * pixels_per_metre, height / 2 - 0.5 - y * pixels_per_metre
            u0, u1 = max(0, int(cu - r) - 2), min(width, int(cu + r) + 3)
            v0, v1 = max(0, int(cv - r) - 2), min(height, int(cv + r) + 3)
            if u0 >= u1 or v0 >= v1:
                continue
            vv, uu = np.mgrid[v0:v1, u0:u1]
            cover = np.clip(0.5 + r - np.hypot(uu - cu, vv - cv), 0.0, 1.0)
            image[v0:v1, u0:u1] = np.maximum(image[v0:v1, u0:u1], cover)
    bgr = np.array(shown.colour[::-1], np.float32) * (255 * shown.brightness)
    out: npt.NDArray[np.uint8] = np.round(image[:, :, None] * bgr).astype(np.uint8)
    return out


class ImageFileProjector:
    def __init__(self, path: str | Path, *, width: int = 1920, height: int = 1080,
                 pixels_per_metre: float = 1000.0) -> None:
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise ConfigError(f"projector image {self.path}: no folder {self.path.parent}")
        if self.path.suffix.lower() != ".png":
            raise ConfigError(f"projector image {self.path}: must be a .png (lossless: the disks' edges matter)")
        self.size = (width, height)
        self.pixels_per_metre = pixels_per_metre
        self._shown: Shown | None = None
        self.writes = 0

    def show(self, shown: Shown) -> None:
        if shown == self._shown:
            return
        image = beacon_image(shown, *self.size, self.pixels_per_metre)
        g = shown.geometry
        reach = max(g.a, g.b / 2) + g.r
        if shown.on and reach * self.pixels_per_metre > min(self.size) / 2:
            need = reach * self.pixels_per_metre
            raise ConfigError(f"projector image: a beacon {reach:.2f} m from M needs {need:.0f} px at "
                              f"{self.pixels_per_metre:g} px/m; the image is {self.size[0]}x{self.size[1]}")
        tmp = self.path.with_name(f".{self.path.name}.tmp.png")
        if not cv2.imwrite(str(tmp), image):
            raise ConfigError(f"projector image {self.path}: could not write it")
        os.replace(tmp, self.path)
        self._shown = shown
        self.writes += 1

    def refresh(self, now: float) -> None:
        del now

    def close(self) -> None:
        pass
