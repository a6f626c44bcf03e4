"""What a real projector does to the beacon it throws on the ceiling. Pure.

A navigator's projector sits on its body, ``height_m`` above the floor, below the beacon's origin,
and is designed to put the three disks at their nominal places on the ceiling. Real optics differ:

- **tilt** (``tilt_x``, ``tilt_y``, rad, about G's x and y): a projector not quite vertical moves
  every ray; the disks land elsewhere (keystone), as ellipses, and the triangle is no longer quite
  the nominal one. A navigator that does not know its tilt announces the nominal B in G: the error
  is its robots' error in G (about (H - h) x tilt: 2.5 cm per degree under a 2.7 m ceiling);
- **defocus** (``defocus_m``): the disks' edges blurred on the ceiling, a Gaussian of that sigma;
- **vignetting** (``vignetting``): the share of brightness lost at ``edge_m`` from the optical axis
  on the ceiling (quadratic in the distance), so the three disks differ in brightness;
- **ambient** (``ambient``): room light on the ceiling, in grey levels, which lifts the ceiling and
  the disks alike and so lowers the disks' contrast against the sensor's clipping at 255.

``place`` maps the disks' nominal centres to where this projector puts them, with each one's local
shape (the Jacobian of the mapping: a disk's image is that affine map of a circle) and brightness.
The rays' geometry is the navigator's own model of its projector (``navigator.keystone``): a
navigator calibrated to the sim's tilt announces the beacon where these disks land.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from navigator.keystone import landed
from swarm.core.errors import ConfigError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ProjectorOptics:
    height_m: float = 0.15  # the projector's lens above the floor
    tilt_x: float = 0.0  # rad: its optical axis turned about G's x axis (towards -y)
    tilt_y: float = 0.0  # rad: about G's y axis (towards +x)
    defocus_m: float = 0.0  # sigma of the disks' edge blur on the ceiling
    vignetting: float = 0.0  # share of brightness lost at edge_m from the axis
    edge_m: float = 0.6  # the projected image's half-width on the ceiling, where vignetting is given
    ambient: float = 0.0  # grey levels of room light on the ceiling

    def __post_init__(self) -> None:
        for name in ("height_m", "tilt_x", "tilt_y", "defocus_m", "vignetting", "edge_m", "ambient"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"projector.{name} must be finite, got {getattr(self, name)}")
        if abs(self.tilt_x) > 0.2 or abs(self.tilt_y) > 0.2:
            raise ConfigError("projector tilts must be within 0.2 rad (11 deg)")
        if not (0.0 <= self.vignetting < 1.0 and self.defocus_m >= 0 and self.edge_m > 0 and self.ambient >= 0
                and self.height_m >= 0):
            raise ConfigError("projector: vignetting in [0, 1), defocus_m, ambient and height_m >= 0, edge_m > 0")

    @property
    def ideal(self) -> bool:
        return self == ProjectorOptics(height_m=self.height_m, edge_m=self.edge_m)

    def _map(self, nominal_xy: FloatArray, lens_xy: FloatArray, ceiling: float) -> FloatArray:
        return landed(nominal_xy, lens_xy, ceiling, lens_height=self.height_m, tilt_x=self.tilt_x, tilt_y=self.tilt_y)

    def place(self, nominal_xy: npt.ArrayLike, lens_xy: npt.ArrayLike, ceiling: float
              ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Where the projector at ``lens_xy`` (G, below the beacon) puts disks designed for
        ``nominal_xy`` (N, 2) on a ceiling ``ceiling`` m high: centres (N, 2), the local Jacobians
        (N, 2, 2) of the mapping, and brightness factors (N,) (vignetting)."""
        if ceiling <= self.height_m:
            raise ConfigError(f"the ceiling ({ceiling} m) must be above the projector ({self.height_m} m)")
        nominal = np.asarray(nominal_xy, dtype=np.float64).reshape(-1, 2)
        lens = np.asarray(lens_xy, dtype=np.float64).reshape(2)
        centres = self._map(nominal, lens, ceiling)
        h = 1e-4
        jac = np.empty((len(nominal), 2, 2))
        for k, step in enumerate((np.array([h, 0.0]), np.array([0.0, h]))):
            ahead, behind = self._map(nominal + step, lens, ceiling), self._map(nominal - step, lens, ceiling)
            jac[:, :, k] = (ahead - behind) / (2 * h)
        axis = self._map(lens.reshape(1, 2), lens, ceiling)[0]  # where the optical axis meets the ceiling
        rho = np.hypot(*(centres - axis).T)
        bright = np.clip(1.0 - self.vignetting * (rho / self.edge_m) ** 2, 0.0, 1.0)
        return centres, jac, bright
