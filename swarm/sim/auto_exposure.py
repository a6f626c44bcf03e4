"""A simulated camera's auto-exposure: the gain of its next frame, from the mean grey of the last.

The renderer takes the gain (``CeilingRenderer.render(..., gain=g)``: the scene times g before the
sensor's noise and its clipping at 255); this loop chooses it, frame after frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError

U8Image = npt.NDArray[np.uint8]


@dataclass
class AutoExposure:
    """A camera's auto-exposure: it meters each frame's mean grey and moves its gain (exposure
    time) towards ``target`` by the share ``rate`` per frame (in log), within [``min_gain``,
    ``max_gain``] (the frame period bounds the exposure; 1 is the exposure the ceiling's design
    level was set for). One per camera: it has state."""

    target: float = 80.0  # mean grey it aims at (about the sim's ceiling under every lamp)
    min_gain: float = 0.35
    max_gain: float = 3.0
    rate: float = 0.6
    gain: float = 1.0

    def __post_init__(self) -> None:
        if not (0 < self.target < 255 and 0 < self.min_gain <= self.max_gain and 0 < self.rate <= 1):
            raise ConfigError(f"auto-exposure: target in (0, 255), 0 < min_gain <= max_gain, rate in (0, 1], got "
                              f"{self.target}, {self.min_gain}, {self.max_gain}, {self.rate}")

    def update(self, frame: U8Image) -> float:
        """The gain for the next frame, after metering ``frame`` (taken at the present gain)."""
        mean = max(float(np.mean(frame)), 1.0)
        self.gain = float(np.clip(self.gain * (self.target / mean) ** self.rate, self.min_gain, self.max_gain))
        return self.gain
