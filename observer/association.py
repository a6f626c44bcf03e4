"""Which spot is which track's, and which tracks came too close to tell (pure, on a ``TrackTable``).

Every track predicts its position with its Kalman filter; each spot extends at most one track
and each track takes at most one spot, by optimal assignment of distances within each track's
gate (a few sigmas of its predicted position, within [gate_px, max_gate_px]). An identified
track whose code predicts a pure colour this frame pays for a spot of the other colour, so two
robots passing close keep their own lights. Tracks near another may have swapped lights
(``ambiguous``) or shared one spot (``merged``); spots near another show a mix of colours
(``crowded_spots``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment  # type: ignore[import-untyped]
from scipy.spatial.distance import cdist  # type: ignore[import-untyped]

from observer import kalman
from observer.track_state import FloatArray, IntArray, TrackTable
from observer.tracker_params import TrackerParams

BoolArray = npt.NDArray[np.bool_]
_FAR = 1e9
_EMPTY = np.zeros(0, dtype=np.int64)


def associate(T: TrackTable, z: FloatArray, beta: FloatArray, expected: FloatArray, params: TrackerParams,
              meas_var_px2: float) -> tuple[IntArray, IntArray]:
    """Rows of the tracks and the columns of the spots ``z`` (M, 2) they take. ``beta``: the spots'
    blue shares; ``expected``: each track's sure colour this frame (NaN: none). Marks ``T.risk``
    on tracks another light came near, or that pick up a light after coasting: they may have
    swapped, so their next runs are checked strictly."""
    p = params
    if len(T) == 0 or len(z) == 0:
        return _EMPTY, _EMPTY
    d = cdist(T.x[:, :2], z)
    gate = np.minimum(np.maximum(p.gate_sigmas * kalman.innovation_sigma(T.P, meas_var_px2), p.gate_px),
                      p.max_gate_px)
    allowed = d <= gate[:, None]
    crowded = (d <= 2.0 * gate[:, None]).sum(axis=1) >= 2
    T.risk[crowded | ((T.missed >= 2) & allowed.any(axis=1))] = p.risk_runs
    any_row = allowed.any(axis=1)
    if not any_row.any():
        return _EMPTY, _EMPTY
    ri = np.flatnonzero(any_row)
    ci = np.flatnonzero(allowed.any(axis=0))
    sub_allowed = allowed.take(ri, axis=0).take(ci, axis=1)  # (np.ix_ costs several times more)
    cost = d.take(ri, axis=0).take(ci, axis=1)
    sure_colour = expected[ri]  # NaN where no colour is predicted with confidence
    sure = np.isfinite(sure_colour)
    if sure.any():
        wrong = np.abs(beta[ci][None, :] - sure_colour[:, None]) > 0.5 + p.pure_share
        cost = cost + np.where(sure[:, None] & wrong, p.colour_cost_px, 0.0)
    cost = np.where(sub_allowed, cost, _FAR)
    r_idx, c_idx = linear_sum_assignment(cost)
    ok = sub_allowed[r_idx, c_idx]
    return ri[r_idx[ok]].astype(np.int64), ci[c_idx[ok]].astype(np.int64)


def crowded_spots(z: FloatArray, radius_px: float) -> BoolArray:
    """Spots with another spot within ``radius_px``: two lights' cores overlap there."""
    if len(z) < 2:
        return np.zeros(len(z), dtype=bool)
    d = cdist(z, z)
    np.fill_diagonal(d, np.inf)
    return np.asarray(d.min(axis=1) <= radius_px)


def near_other_track(T: TrackTable, crowd_px: float) -> BoolArray:
    """Tracks whose predicted position is within ``crowd_px`` of another's: their lights may have
    merged into one spot."""
    if len(T) < 2:
        return np.zeros(len(T), dtype=bool)
    d = cdist(T.x[:, :2], T.x[:, :2])
    np.fill_diagonal(d, np.inf)
    d[:, (T.code < 0) & (T.missed > 0)] = np.inf  # a candidate that lost its light is no other light
    return np.asarray(d.min(axis=1) <= crowd_px)


def ambiguous(T: TrackTable, rows: IntArray, cols: IntArray, z: FloatArray, near: BoolArray,
              params: TrackerParams) -> BoolArray:
    """Tracks near another whose spots could as well be the other way round: either of the two took
    no spot (merged lights), or swapping their spots costs less than ``swap_margin_px`` more.
    Clears ``T.unconfirmed`` of a pair that went through a merge on their own motion and parted
    each where its motion said."""
    p = params
    out = np.zeros(len(T), dtype=bool)
    idx = np.flatnonzero(near)
    if len(idx) == 0:
        return out
    spot = np.full(len(T), -1, dtype=np.int64)
    spot[rows] = cols
    d = cdist(T.x[idx, :2], T.x[:, :2])
    d[np.arange(len(idx)), idx] = np.inf
    partner = d.argmin(axis=1)
    for i, j in zip(idx.tolist(), partner.tolist()):
        a, b = spot[i], spot[j]
        if a < 0 or b < 0:
            out[i] = True
            continue
        here = math.dist(T.x[i, :2], z[a]) + math.dist(T.x[j, :2], z[b])
        swapped = math.dist(T.x[i, :2], z[b]) + math.dist(T.x[j, :2], z[a])
        out[i] = swapped - here < p.swap_margin_px
        if (T.unconfirmed[i] and T.coasted[i] and T.coasted[j] and here <= p.gate_px
                and swapped - here >= p.crowd_px):
            # both went on by their own motion through a merge, and the lights parted each where its
            # own track's motion said: no swap (a pair that kept two spots may have swapped them)
            T.unconfirmed[i] = False
    return out


def merged(T: TrackTable, rows: IntArray, cols: IntArray, z: FloatArray, near: BoolArray, crowd_px: float
           ) -> tuple[IntArray, IntArray]:
    """Identified tracks that took no spot but lie, near another track, within ``crowd_px`` of a
    spot another track took: two robots' lights merged into one spot as they pass (its centre
    lies between the two). Returns those rows and the spot each shares."""
    took = np.zeros(len(T), dtype=bool)
    took[rows] = True
    lonely = np.flatnonzero(~took & near & (T.code >= 0))
    if len(lonely) == 0 or len(rows) == 0:
        return _EMPTY, _EMPTY
    d = cdist(T.x[lonely, :2], z[cols])
    ok = d.min(axis=1) <= crowd_px
    return lonely[ok].astype(np.int64), cols[d.argmin(axis=1)[ok]].astype(np.int64)
