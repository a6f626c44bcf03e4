"""The beacon locators behind one interface, chosen by name (``swarm locate --method``).

A locator takes one frame and returns a ``BeaconFix`` or a ``NoBeacon`` with the reason:

- ``disks`` (the default): coarse-to-fine disk detection with sub-pixel centres, distortion and
  mount corrected on the ceiling, the triple chosen by the known geometry, verified by shape,
  vertex spacing, handedness and the MN/QJ angle, then a least-squares rigid fit
  (``robot.beacon_locator``);
- ``paper``: Duan et al. 2023 as written, the baseline (``robot.paper_locator``).
"""

from __future__ import annotations

from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from robot.beacon_locator import BeaconFix, BeaconLocator, NoBeacon
from robot.paper_locator import PaperLocator
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.errors import ConfigError

DEFAULT_METHOD = "disks"


class Locator(Protocol):
    def locate(self, image: npt.NDArray[np.uint8]) -> BeaconFix | NoBeacon: ...


def make_locator(method: str, *, camera: UpwardCamera, geometry: BeaconGeometry, ceiling_height: float) -> Locator:
    """The locator called ``method`` for this camera, beacon and ceiling."""
    if method == "disks":
        return BeaconLocator(camera=camera, geometry=geometry, ceiling_height=ceiling_height)
    if method == "paper":
        return PaperLocator(camera=camera, geometry=geometry, ceiling_height=ceiling_height)
    raise ConfigError(f"unknown locator method {method!r} (methods: {', '.join(METHODS)})")


METHODS = ("disks", "paper")


def synthetic_frame(camera: UpwardCamera, geometry: BeaconGeometry, ceiling_height: float) -> npt.NDArray[np.uint8]:
    """A frame with the beacon drawn straight above the camera: to warm a locator up before timing it."""

    info = camera.info
    image = np.full((info.height, info.width), 60, np.uint8)
    centres = camera.ceiling_to_pixels(geometry.points_in_beacon() - [geometry.a / 3, 0.0], ceiling_height)
    focal = float(np.sqrt(camera.K[0, 0] * camera.K[1, 1]))
    radius = max(1, round(geometry.r * focal / (ceiling_height - camera.h_cam)))
    for u, v in centres:
        if np.isfinite(u) and np.isfinite(v):
            cv2.circle(image, (round(u), round(v)), radius, 230, -1, cv2.LINE_AA)
    return image
