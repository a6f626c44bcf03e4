"""Blink codes of LEDs on their own clocks: colour shares, runs between switches, and code matching.

Pure: numbers in, numbers out. A robot's LED shows blue for ``blue`` frames, then green for
``green`` frames (frames of the camera's *nominal* rate), but it runs on its own clock: its rate
is a little off the camera's (an RC oscillator: up to 1-2 %), its switches fall anywhere inside
a frame, and an exposure that straddles a switch sees both colours. Cameras also drop and double
frames. So a code is not read frame by frame against a frame-locked template; it is read as
**runs**: the stretches between two colour switches, each measured to a fraction of a frame.

**Colour share.** Each spot's blue share ``beta`` in [0, 1] is the share of its exposure during
which the LED was blue: the colour classifier's logit mapped linearly between the logits of a
pure green and a pure blue LED (``ShareScale``; light adds, so a mixed frame's (B, G) and hence
its logit are linear in beta).

**Switch times.** Frame k's exposure is centred on slot k (slots count nominal camera frames). A
switch between frames k and k+1, where ``s_k`` and ``s_k1`` are the old colour's shares in the
two frames, is at ``k - 0.5 + s_k + s_k1``: exact when the exposure is the whole frame, within a
quarter of a frame at half a frame's exposure, whatever the phase. A run's duration is the
difference of the switch times at its ends, so a run of ``n`` LED frames measures ``n / rate``,
and the span of several consecutive runs carries only the two end switches' errors: the rate is
measured better the longer the span.

**Matching runs to codes** (``match_runs``). Each run is compared with what a code predicts for a
run of its colour, at the rate the agreeing runs give (within ``max_rate_error``): it *agrees*
(within ``duration_tol``), *slips* (a frame off: a dropped or doubled frame inside it, or at its
switch, which then moves by up to half a frame more) or *conflicts*. A light's blue runs may all
read a little short and its green runs as much long (a share scale a little off, a saturated
core): that offset is measured per code too, within ``max_offset``. The cost of a code is slips +
3 x conflicts; a code whose rate would have to be off by more than ``max_rate_error`` conflicts
outright.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
SLIP_COST = 1
CONFLICT_COST = 3
RATE_COST = 100  # a rate out of bounds: no match at all


@dataclass(frozen=True)
class BlinkParams:
    """How runs are matched to codes. Durations are in camera frames (of the nominal rate)."""

    duration_tol: float = 0.35  # a run agrees with a code within this many frames (switch-time errors)
    max_offset: float = 0.3  # frames a light's blue runs may read short and its green runs long (or back):
    #   a share scale a little off its true levels, a saturated core that mixes unevenly
    span_tol: float = 0.5  # frames of error allowed on a span of runs when measuring the rate
    max_rate_error: float = 0.025  # an LED's clock may be off the camera's by this fraction
    min_runs: int = 4  # complete runs before a code is matched (both colours)
    min_span: float = 24.0  # ... spanning at least this many frames (evidence grows with time, not runs)
    max_runs: int = 8  # runs looked at for a match
    reacquire_runs: int = 2  # runs that give a lost robot back its identity near where it was lost
    return_runs: int = 1  # ... to a light that appeared only since it was lost (back from behind something)

    def __post_init__(self) -> None:
        for name in ("duration_tol", "span_tol", "max_rate_error", "min_span"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"blink.{name} must be a non-negative number, got {value!r}")
        if not 0 < self.duration_tol < 0.5:
            raise ConfigError(f"blink.duration_tol must be in (0, 0.5) frames, got {self.duration_tol}")
        if not 2 <= self.min_runs <= self.max_runs:
            raise ConfigError(f"blink: need 2 <= min_runs <= max_runs, got {self.min_runs}, {self.max_runs}")
        if not 1 <= self.reacquire_runs <= self.max_runs:
            raise ConfigError(f"blink.reacquire_runs must be in 1..max_runs, got {self.reacquire_runs}")
        if not 1 <= self.return_runs <= self.reacquire_runs:
            raise ConfigError(f"blink.return_runs must be in 1..reacquire_runs, got {self.return_runs}")


@dataclass
class ShareScale:
    """Blue share from the colour classifier's logit: 0 at a pure green LED's logit, 1 at a pure
    blue one's. The two levels start at ``+-level`` and follow the identified LEDs (``learn``)."""

    blue: float = 2.0
    green: float = -2.0
    rate: float = 0.02  # weight of a new observation in the running levels

    def share(self, logit: npt.ArrayLike) -> FloatArray:
        z = np.asarray(logit, dtype=np.float64)
        span = self.blue - self.green
        return np.asarray(np.clip((z - self.green) / span, 0.0, 1.0))

    def learn(self, logit_blue: npt.ArrayLike, logit_green: npt.ArrayLike) -> None:
        """Logits of frames known to be pure blue and pure green (identified LEDs mid-run)."""
        b = np.asarray(logit_blue, dtype=np.float64)
        g = np.asarray(logit_green, dtype=np.float64)
        # (the sum over the count: what np.mean computes, without its overhead on a few values)
        if len(b):
            self.blue += self.rate * (float(b.sum()) / len(b) - self.blue)
        if len(g):
            self.green += self.rate * (float(g.sum()) / len(g) - self.green)
        if self.blue - self.green < 0.5:  # never collapse: keep the levels apart
            mid = (self.blue + self.green) / 2
            self.blue, self.green = mid + 0.25, mid - 0.25


def switch_time(slot_before: npt.ArrayLike, old_share_before: npt.ArrayLike,
                old_share_after: npt.ArrayLike) -> FloatArray:
    """Slot time of a colour switch between frame ``slot_before`` and the next one, from the old
    colour's share in each of the two frames (see the module docstring)."""
    return np.asarray(np.asarray(slot_before, dtype=np.float64) - 0.5 + np.asarray(old_share_before)
                      + np.asarray(old_share_after))


@dataclass(frozen=True)
class RunMatch:
    """Costs of every code against some runs: ``cost`` (K,), the rate each code implies (K,) (LED
    frames per camera frame), and per code the count of agreeing, slipped and conflicting runs."""

    cost: IntArray
    rate: FloatArray
    offset: FloatArray
    agree: IntArray
    slips: IntArray
    conflicts: IntArray


def expected_durations(sides: npt.ArrayLike, blue: npt.ArrayLike, green: npt.ArrayLike) -> FloatArray:
    """(K, m): what each code (``blue``, ``green`` (K,)) predicts for runs of colours ``sides`` (m,) (+1 / -1)."""
    s = np.asarray(sides).reshape(1, -1)
    b = np.asarray(blue, dtype=np.float64).reshape(-1, 1)
    g = np.asarray(green, dtype=np.float64).reshape(-1, 1)
    return np.asarray(np.where(s > 0, b, g))


def match_runs(sides: npt.ArrayLike, durations: npt.ArrayLike, blue: npt.ArrayLike, green: npt.ArrayLike,
               params: BlinkParams, rate: FloatArray | None = None, offset: FloatArray | None = None) -> RunMatch:
    """Every code against consecutive runs of colours ``sides`` (m,) and ``durations`` (m,) frames.

    ``rate``: the LED's rate if known (K,) (an identified track's); else each code's rate is
    measured from the runs that agree with it at the nominal rate. ``offset``: how much longer
    the light's green runs read than its blue ones, halved (K,), if known; else measured from the
    runs (the median residuals of each colour), within ``max_offset``.
    """
    side = np.asarray(sides).reshape(1, -1)
    d = np.asarray(durations, dtype=np.float64).reshape(1, -1)
    expected = expected_durations(sides, blue, green)  # (K, m) LED frames
    k = expected.shape[0]
    if rate is None:
        near = np.abs(d - expected) <= params.duration_tol + params.max_rate_error * expected
        n_near = near.sum(axis=1)
        span_d = np.where(near, d, 0.0).sum(axis=1)
        span_e = np.where(near, expected, 0.0).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            measured = np.where(n_near > 0, span_e / np.where(span_d > 0, span_d, 1.0), 1.0)
        # the rate a span of runs can show: the clock's error plus the switch times' error over the span
        slack = params.max_rate_error + params.span_tol / np.maximum(span_d, 1.0)
        out_of_bounds = np.abs(measured - 1.0) > slack
        rho = np.clip(measured, 1.0 - params.max_rate_error, 1.0 + params.max_rate_error)
    else:
        rho = np.asarray(rate, dtype=np.float64).reshape(k)
        out_of_bounds = np.zeros(k, dtype=bool)
    signed = d - expected / rho[:, None]  # (K, m)
    if offset is None:
        blue_runs = side[0] > 0
        r_blue = _row_median(signed[:, blue_runs]) if blue_runs.any() else np.zeros(k)
        r_green = _row_median(signed[:, ~blue_runs]) if (~blue_runs).any() else np.zeros(k)
        off = np.clip(0.5 * (r_green - r_blue), -params.max_offset, params.max_offset)
    else:
        off = np.asarray(offset, dtype=np.float64).reshape(k)
    residual = np.abs(signed - np.where(side > 0, -off[:, None], off[:, None]))
    agree = residual <= params.duration_tol
    # a frame dropped or doubled inside the run, or at its switch (the switch time is then off by up
    # to half a frame, so one run may lose up to 1.5 frames and its neighbour gain the half back)
    slip = ~agree & (residual <= 1.5 + params.duration_tol)
    conflict = ~agree & ~slip
    n_agree = agree.sum(axis=1)
    n_slip = slip.sum(axis=1)
    n_conf = conflict.sum(axis=1)
    cost = SLIP_COST * n_slip + CONFLICT_COST * n_conf + RATE_COST * out_of_bounds
    return RunMatch(cost=cost.astype(np.int64), rate=rho, offset=off, agree=n_agree.astype(np.int64),
                    slips=n_slip.astype(np.int64), conflicts=n_conf.astype(np.int64))


def _row_median(values: FloatArray) -> FloatArray:
    """The median of each row of ``values`` (K, n), n >= 1 (np.median's overhead is several
    times the work on a few runs)."""
    v = np.sort(values, axis=1)
    n = v.shape[1]
    return np.asarray(0.5 * (v[:, (n - 1) // 2] + v[:, n // 2]))


def run_cost(side: int, duration: float, blue: int, green: int, rate: float, offset: float,
             params: BlinkParams) -> int:
    """The cost of one run against one code at a known rate and offset (``match_runs`` for a single
    run and code, without arrays: an identified track checks each run it completes)."""
    expected = (blue if side > 0 else green) / rate
    residual = abs(duration - expected + (offset if side > 0 else -offset))
    if residual <= params.duration_tol:
        return 0
    return SLIP_COST if residual <= 1.5 + params.duration_tol else CONFLICT_COST


def fit_code(sides: Sequence[int], durations: Sequence[float], blue: int, green: int,
             params: BlinkParams) -> tuple[float, float] | None:
    """The rate and colour offset of one code fitted to a few runs (an identified track following its
    LED's clock), as ``match_runs`` measures them; None when fewer than two runs agree. Plain
    Python: a handful of runs, every few frames."""
    expected = [blue if sd > 0 else green for sd in sides]
    near = [(e, d) for e, d in zip(expected, durations)
            if abs(d - e) <= params.duration_tol + params.max_rate_error * e]
    if len(near) < 2:
        return None
    rate = sum(e for e, _ in near) / sum(d for _, d in near)
    rate = min(max(rate, 1.0 - params.max_rate_error), 1.0 + params.max_rate_error)
    r_blue = [d - e / rate for sd, e, d in zip(sides, expected, durations) if sd > 0]
    r_green = [d - e / rate for sd, e, d in zip(sides, expected, durations) if sd <= 0]
    offset = 0.5 * ((statistics.median(r_green) if r_green else 0.0) - (statistics.median(r_blue) if r_blue else 0.0))
    return rate, min(max(offset, -params.max_offset), params.max_offset)


def best_code(match: RunMatch, allowed: npt.NDArray[np.bool_], *, max_cost: int, margin: int = 2) -> int | None:
    """The code that fits: the cheapest among all codes, no dearer than ``max_cost``, allowed, and at
    least ``margin`` cheaper than every other code (allowed or not). None when none is sure."""
    cost = match.cost
    if len(cost) == 0:
        return None
    order = np.argsort(cost, kind="stable")
    best = int(order[0])
    if cost[best] > max_cost or not allowed[best]:
        return None
    if len(cost) > 1 and cost[order[1]] < cost[best] + margin:
        return None
    return best
