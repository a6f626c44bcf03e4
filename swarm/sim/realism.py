"""How real the simulated overhead camera's world is: one switch per effect.

``OverheadWorld`` holds every effect of a real camera and real LEDs that the simulator renders;
``REALISTIC`` (the default everywhere) has them all on, ``IDEAL`` all off (frame-locked LEDs, every
frame delivered on time, no lens distortion, no compression, static distractors), for debugging.
Its field names are the config keys of ``swarm.sim.config.SimOverhead`` (``swarm sim
overhead.drop_rate=0.02``), and ``OVERHEAD_OFF`` is what the ``ideal`` profile sets them to
(``swarm.sim.profiles``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from swarm.core.errors import ConfigError

# plumb_bob (k1, k2, p1, p2, k3) of a cheap wide-angle USB webcam lens: barrel distortion
WEBCAM_DISTORTION = (-0.2, 0.05, 0.0008, -0.0006, 0.0)
NO_DISTORTION = (0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class OverheadWorld:
    """The realism of the overhead camera's world; see the module docstring.

    - ``led_rate_error``: each LED's rate factor is 1 + eps, eps ~ U(-e, +e) (swarm.sim.led_clock)
    - ``led_async``: a continuous random phase per LED (False: a whole-frame phase, frame-locked)
    - ``exposure_frac``: the exposure, as a share of a frame period
    - ``jitter_ms``: sigma of the capture-time jitter (Gaussian, clipped at 3 sigma)
    - ``drop_rate``, ``dup_rate``: per-frame probability of a lost frame / of an image delivered twice
    - ``jpeg_quality``: JPEG compression of every frame, as an MJPG webcam does (0: off)
    - ``distortion``: the lens' plumb_bob (k1, k2, p1, p2, k3); H_image_to_world is then on
      undistorted pixels (conventions.md)
    - ``glare``: a specular reflection drifting across the floor
    - ``lamps``: steady lamps in view (with distractors on)
    - ``close_passes``: in a clip, pairs of robots crossing 3-5 cm apart (the live sim's robots
      drive themselves)
    """

    led_rate_error: float = 0.01
    led_async: bool = True
    exposure_frac: float = 0.5
    jitter_ms: float = 2.0
    drop_rate: float = 0.01
    dup_rate: float = 0.003
    jpeg_quality: int = 75
    distortion: tuple[float, float, float, float, float] = WEBCAM_DISTORTION
    glare: bool = True
    lamps: int = 2
    close_passes: int = 2

    def __post_init__(self) -> None:
        check_world_values(self)


def check_world_values(w: Any) -> None:
    """ConfigError (one line) for an out-of-range effect value of ``w`` (an OverheadWorld or a
    SimOverhead: the same field names)."""
    if not (0.0 <= w.led_rate_error < 0.2):
        raise ConfigError(f"overhead.led_rate_error must be in [0, 0.2), got {w.led_rate_error}")
    if not (0.0 < w.exposure_frac <= 1.0):
        raise ConfigError(f"overhead.exposure_frac must be in (0, 1], got {w.exposure_frac}")
    if not (0.0 <= w.jitter_ms <= 20.0) or not math.isfinite(w.jitter_ms):
        raise ConfigError(f"overhead.jitter_ms must be in [0, 20], got {w.jitter_ms}")
    for name in ("drop_rate", "dup_rate"):
        value = getattr(w, name)
        if not 0.0 <= value < 0.5:
            raise ConfigError(f"overhead.{name} must be in [0, 0.5), got {value}")
    if not 0 <= w.jpeg_quality <= 100:
        raise ConfigError(f"overhead.jpeg_quality must be 1..100 (0: off), got {w.jpeg_quality}")
    d = tuple(w.distortion)
    if len(d) != 5 or not all(math.isfinite(c) for c in d) or abs(d[0]) > 1.0 or any(abs(c) > 0.05 for c in d[2:4]):
        raise ConfigError(f"overhead.distortion must be plumb_bob [k1, k2, p1, p2, k3] with |k1| <= 1 and "
                          f"|p1|, |p2| <= 0.05, got {list(d)}")
    if not 1 <= w.lamps <= 8:
        raise ConfigError(f"overhead.lamps must be 1..8, got {w.lamps}")
    if not 0 <= getattr(w, "close_passes", 0) <= 20:
        raise ConfigError(f"overhead.close_passes must be 0..20, got {w.close_passes}")


# the 'off' value of every effect key: what the ideal profile sets
OVERHEAD_OFF: dict[str, Any] = {
    "led_rate_error": 0.0,
    "led_async": False,
    "jitter_ms": 0.0,
    "drop_rate": 0.0,
    "dup_rate": 0.0,
    "jpeg_quality": 0,
    "distortion": NO_DISTORTION,
    "glare": False,
    "lamps": 1,
    "close_passes": 0,
}

REALISTIC = OverheadWorld()
IDEAL = replace(REALISTIC, **OVERHEAD_OFF)


def world_from(config: Any, base: OverheadWorld = REALISTIC) -> OverheadWorld:
    """The OverheadWorld of a config section holding (some of) its keys, e.g. a SimOverhead; the
    keys it has not (close_passes: a clip's) from ``base``."""
    return replace(base, **{f.name: getattr(config, f.name) for f in fields(OverheadWorld) if hasattr(config, f.name)})
