"""A blinking LED on its own clock, as a camera exposure sees it (pure).

The model the simulator and the observer's decoder share: an LED blinking a (blue,
green) code has a rate factor ``1 + eps`` against the camera's nominal frame rate and a continuous
phase ``phi`` in [0, P), P = blue + green, in LED "frames". Its pattern position at camera time
``t`` (seconds) is

    s(t) = phi + t * fps_nominal * (1 + eps)

and it is blue while ``s mod P < blue``, green otherwise. Times here are mostly in nominal camera
frames, ``tau = t * fps_nominal`` (so frame k of an ideal camera starts at tau = k, exactly).

An exposure over [tau0, tau1] sees the LED blue for the share ``beta`` of it
(``blue_share``); the camera records the additive light ``beta * blue + (1 - beta) * green``.
With eps = 0, an integer phi and an exposure that starts on a frame boundary and is at most one
frame long, beta is 0 or 1: the LED is frame-locked (the ideal world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm.core.errors import ConfigError

Colour = Literal["blue", "green"]


def blink_colour(blue: int, green: int, phase: int, frame: int) -> Colour:
    """The colour of a frame-locked LED of blink code (blue, green) at ``frame``, started at ``phase``
    (conventions.md): blue for ``blue`` frames, then green for ``green`` frames, repeating."""
    if blue < 1 or green < 1:
        raise ConfigError(f"blink code intervals must be positive, got blue {blue}, green {green}")
    return "blue" if (phase + frame) % (blue + green) < blue else "green"


@dataclass(frozen=True)
class LedClock:
    """One LED's blink clock: code intervals ``blue``, ``green`` (LED frames, may be fractional for a
    foreign light), ``rate`` = 1 + eps, ``phase`` phi in [0, blue + green)."""

    blue: float
    green: float
    phase: float = 0.0
    rate: float = 1.0

    def __post_init__(self) -> None:
        if not (self.blue > 0 and self.green > 0 and math.isfinite(self.blue + self.green)):
            raise ConfigError(f"LED clock: blue and green intervals must be positive, got {self.blue}, {self.green}")
        if not (0.5 < self.rate < 2.0):
            raise ConfigError(f"LED clock: rate factor must be near 1, got {self.rate}")
        if not (0.0 <= self.phase < self.period):
            raise ConfigError(f"LED clock: phase must be in [0, {self.period}), got {self.phase}")

    @property
    def period(self) -> float:
        """P = blue + green, in LED frames."""
        return self.blue + self.green

    @property
    def eps(self) -> float:
        return self.rate - 1.0

    @staticmethod
    def random(blue: float, green: float, rng: np.random.Generator, rate_error: float = 0.01, *,
               whole_phase: bool = False) -> LedClock:
        """A clock with eps ~ U(-rate_error, +rate_error) and phi ~ U[0, P) (continuous), or a whole
        number of frames with ``whole_phase`` (rate_error 0 and whole_phase: frame-locked)."""
        if not 0.0 <= rate_error < 0.5:
            raise ConfigError(f"led_rate_error must be in [0, 0.5), got {rate_error}")
        eps = float(rng.uniform(-rate_error, rate_error)) if rate_error > 0 else 0.0
        period = blue + green
        whole = float(rng.integers(max(int(period), 1))) if whole_phase else None
        phase = whole if whole is not None else float(rng.uniform(0.0, period)) % period
        return LedClock(blue, green, phase, 1.0 + eps)

    def position(self, tau: float) -> float:
        """s at camera time ``tau`` (nominal camera frames)."""
        return self.phase + tau * self.rate

    def is_blue(self, tau: float) -> bool:
        return self.position(tau) % self.period < self.blue

    def colour(self, tau: float) -> Colour:
        return "blue" if self.is_blue(tau) else "green"

    def _blue_amount(self, s: float) -> float:
        """LED frames of blue in [0, s): B(s) = floor(s / P) * blue + min(s mod P, blue)."""
        cycles = math.floor(s / self.period)
        return cycles * self.blue + min(s - cycles * self.period, self.blue)

    def blue_share(self, tau0: float, tau1: float) -> float:
        """The share of the exposure [tau0, tau1] (camera frames) in which the LED is blue, in [0, 1];
        an instant (tau1 <= tau0): 1 or 0."""
        s0, s1 = self.position(tau0), self.position(tau1)
        if s1 <= s0:
            return 1.0 if self.is_blue(tau0) else 0.0
        share = (self._blue_amount(s1) - self._blue_amount(s0)) / (s1 - s0)
        return min(max(share, 0.0), 1.0)
