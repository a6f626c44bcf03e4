"""Each track's runs: its light's colour switches to a fraction of a frame, the runs between them,
what its code predicts now, and its own colour levels (pure, on a ``TrackTable``; see ``blink``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from observer.blink import ShareScale, switch_time
from observer.track_state import RING, FloatArray, I8Array, IntArray, TrackTable


def extend_runs(T: TrackTable, rows: IntArray, beta: FloatArray, missing: int, slot: int, pure_share: float
                ) -> IntArray:
    """Extend the current run of the tracks ``rows`` with this frame's blue shares ``beta`` (frame
    ``slot``, ``missing`` frames known to be missing before it); close the runs whose colour
    switched. Returns the rows that closed a run this frame."""
    seen = np.zeros(len(T), dtype=bool)
    seen[rows] = True
    T.unseen[~seen] += missing + 1
    if len(rows) == 0:
        return np.zeros(0, dtype=np.int64)
    side = T.side[rows]
    new_side = np.where(beta >= 0.5, 1, -1).astype(np.int8)
    first = side == 0
    changed = ~first & (new_side != side)
    broken = (T.unseen[rows] + missing) >= 2  # two frames in a row unseen: a short run could hide there
    adjacent = T.prev_slot[rows] == slot - 1
    # two mixed frames in a row: an exposure of at most a frame mixes one frame per switch, so a frame
    # went missing at a switch (a drop the time stamps did not show) and the runs there are unknown
    prev = T.prev_share[rows]
    mixed_now = (beta > pure_share) & (beta < 1.0 - pure_share)
    blurred = adjacent & mixed_now & (prev > pure_share) & (prev < 1.0 - pure_share)
    broken |= blurred
    old_before = np.where(side > 0, prev, 1.0 - prev)
    old_now = np.where(side > 0, beta, 1.0 - beta)
    tsw = np.where(adjacent & ~blurred, switch_time(slot - 1, old_before, old_now), np.nan)
    c = rows[changed]
    if len(c):
        dur = tsw[changed] - T.run_start[c]
        dur = np.where(T.run_clean[c] & ~broken[changed], dur, np.nan)
        at = T.n_runs[c] % RING
        T.r_side[c, at] = side[changed]
        T.r_dur[c, at] = dur
        T.n_runs[c] += 1
        T.run_start[c] = tsw[changed]
        T.side[c] = new_side[changed]
        T.run_clean[c] = True
    same = rows[~first & ~changed]
    T.run_clean[same] &= ~broken[~first & ~changed]
    f = rows[first]
    T.side[f] = new_side[first]
    T.run_start[f] = np.nan
    T.run_clean[f] = True
    T.prev_share[rows] = beta
    T.prev_slot[rows] = slot
    T.unseen[rows] = 0
    T.steady[rows] += 1
    T.steady[c] = 0
    return c.astype(np.int64)


def last_runs(T: TrackTable, row: int, min_runs: int, *, span: float | None = None, limit: int = RING
              ) -> tuple[I8Array, FloatArray]:
    """The track's latest consecutive complete runs, oldest first: colours (m,) and durations
    (m,), back to the first unknown duration (or its latest release), at most ``limit``, stopping
    once ``span`` frames are covered by at least ``min_runs`` runs."""
    n = int(T.n_runs[row])
    limit = min(limit, n - int(T.fresh_run[row]))
    sides: list[int] = []
    durs: list[float] = []
    total = 0.0
    for j in range(min(n, RING, limit)):
        at = (n - 1 - j) % RING
        d = float(T.r_dur[row, at])
        if not math.isfinite(d) or d <= 0:
            break
        sides.append(int(T.r_side[row, at]))
        durs.append(d)
        total += d
        if span is not None and total >= span and len(sides) >= min_runs:
            break
    return np.array(sides[::-1], dtype=np.int8), np.array(durs[::-1], dtype=np.float64)


def expected_share(T: TrackTable, rows: IntArray, code_blue: IntArray, code_period: IntArray, slot: int
                   ) -> FloatArray:
    """Blue share each identified row's code predicts in frame ``slot`` when sure (1 or 0), NaN elsewhere.

    The LED's place in its pattern, from the switch that began its current run, its colour and
    its rate, carried on through its code's runs (through frames whose colour was not used: two
    lights merged as robots pass); sure at least half a frame from the nearest switch (an
    exposure centred there does not straddle it; a frame and a half when frames went unseen since,
    as a dropped frame may have gone unnoticed), plus a hundredth of the frames since.
    """
    out = np.full(len(rows), np.nan)
    code, run_start = T.code[rows], T.run_start[rows]  # each gathered once
    ident = (code >= 0) & np.isfinite(run_start) & ~T.doubt[rows]
    if not ident.any():
        return out
    r = rows[ident]
    k = code[ident]
    blue, period = code_blue[k], code_period[k]
    elapsed = slot - run_start[ident]
    position = np.where(T.side[r] > 0, 0.0, blue) + elapsed * T.rate[r]  # LED frames
    m = np.mod(position, period)
    is_blue = m < blue
    to_switch = np.where(is_blue, np.minimum(m, blue - m), np.minimum(m - blue, period - m))
    # a frame or more unseen since that switch (a close encounter): a dropped frame may have gone unnoticed
    slack = np.where(T.run_clean[r] & (T.unseen[r] < 2), 0.5, 1.5) * T.rate[r]
    sure = to_switch >= slack + 0.01 * elapsed
    out[np.flatnonzero(ident)[sure]] = np.where(is_blue[sure], 1.0, 0.0)
    return out


def colour_levels(T: TrackTable, scale: ShareScale) -> None:
    """Each light's own pure-colour levels (its blue shares are measured between them): the 90th
    percentile of its logits above the scale's midpoint and the 10th below it (the scale's
    levels until a light has shown both colours a few times). Lights differ: distance, angle,
    the lens. Extreme percentiles, not medians: a short run's frames are often mixed, and mixed
    frames pulled a median towards the middle (measured: a (2, 2) LED at 15 fps read its blue
    runs 0.8 frame short)."""
    h = T.logit_hist
    mid = 0.5 * (scale.blue + scale.green)
    with np.errstate(invalid="ignore"):
        blue = row_percentile(np.where(h > mid, h, np.nan), 0.9, scale.blue)
        green = row_percentile(np.where(h <= mid, h, np.nan), 0.1, scale.green)
    T.level_green[:] = green
    T.level_blue[:] = np.maximum(blue, green + 0.25 * (scale.blue - scale.green))


def row_percentile(values: npt.NDArray[Any], q: float, default: float, least: int = 3) -> FloatArray:
    """Per row of ``values`` (N, W), NaN where missing: its ``q`` quantile (nearest rank), or
    ``default`` where fewer than ``least`` values. One sort of the whole block (np.nanpercentile
    loops over rows in Python)."""
    v = np.sort(values, axis=1)  # NaN last
    n = np.isfinite(v).sum(axis=1)
    idx = np.clip(np.round(q * (n - 1)).astype(np.int64), 0, v.shape[1] - 1)
    picked = np.take_along_axis(v, idx[:, None], axis=1)[:, 0]
    return np.asarray(np.where(n >= least, picked, default), dtype=np.float64)
