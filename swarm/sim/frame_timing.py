"""When a cheap camera really captures its frames, and which ones it loses or doubles (pure, seeded).

Capture k of a camera at ``fps`` starts its exposure at ``t_k = k / fps + j_k``, the jitter j_k
Gaussian with sigma ``jitter_s`` (clipped to 3 sigma and to a third of a frame, so captures keep
their order). With probability ``drop_rate`` a capture is lost (never delivered); with probability
``dup_rate`` a delivered image is delivered a second time (the same image, the same capture).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from swarm.core.errors import ConfigError


@dataclass(frozen=True)
class Capture:
    """One delivered frame: camera capture index ``k``, its exposure start ``t`` (s from the
    camera's start) and ``tau`` (the same in nominal frames, exactly k without jitter), and whether
    it is a repeat of the previous delivered frame."""

    k: int
    t: float
    tau: float
    duplicate: bool = False


@dataclass(frozen=True)
class FrameFaults:
    """The camera's timing faults: jitter sigma (s), drop and duplicate probabilities per frame."""

    fps: float
    jitter_s: float = 0.0
    drop_rate: float = 0.0
    dup_rate: float = 0.0

    def __post_init__(self) -> None:
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise ConfigError(f"fps must be positive, got {self.fps}")
        if not 0.0 <= self.jitter_s < 0.5 / self.fps:
            raise ConfigError(f"frame jitter must be in [0, half a frame), got {self.jitter_s * 1e3:.3g} ms")
        if not 0.0 <= self.drop_rate < 0.5:
            raise ConfigError(f"drop_rate must be in [0, 0.5), got {self.drop_rate}")
        if not 0.0 <= self.dup_rate < 0.5:
            raise ConfigError(f"dup_rate must be in [0, 0.5), got {self.dup_rate}")

    @property
    def jitter_bound_s(self) -> float:
        """The largest jitter there is: 3 sigma, at most a third of a frame."""
        return min(3.0 * self.jitter_s, 1.0 / (3.0 * self.fps))

    def jitter(self, rng: np.random.Generator) -> float:
        if self.jitter_s <= 0:
            return 0.0
        b = self.jitter_bound_s
        return float(np.clip(rng.normal(0.0, self.jitter_s), -b, b))

    def captures(self, rng: np.random.Generator) -> Iterator[tuple[Capture, bool, bool]]:
        """Every capture in order: (capture, dropped, doubled), forever."""
        k = 0
        while True:
            tau = k + self.jitter(rng) * self.fps
            dropped = self.drop_rate > 0 and bool(rng.random() < self.drop_rate)
            doubled = self.dup_rate > 0 and not dropped and bool(rng.random() < self.dup_rate)
            yield Capture(k, tau / self.fps, tau), dropped, doubled
            k += 1

    def schedule(self, frames: int, rng: np.random.Generator) -> list[Capture]:
        """The first ``frames`` delivered frames (video frames), in order."""
        if frames < 0:
            raise ConfigError(f"frames must be >= 0, got {frames}")
        out: list[Capture] = []
        for capture, dropped, doubled in self.captures(rng):
            if len(out) >= frames:
                break
            if dropped:
                continue
            out.append(capture)
            if doubled and len(out) < frames:
                out.append(replace(capture, duplicate=True))
        return out
