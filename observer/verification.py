"""Checking identities: every identified track's runs and colours against its code, every frame.

Functions of an ``IdentityTracker`` (``observer.tracker``). An identified track checks every run
it completes against its code at its own measured rate: a slip costs a strike, a conflict three;
``release_strikes`` strikes release the identity (a swap, a wrong identity) and the robot is
remembered as lost. A run that outlasts its code is overdue: the track stops reporting its id at
once (``doubt``) and releases it if the run goes on a frame more. Its colour each frame is held
against what its code is sure of; after a close encounter a contradiction is first explained by
a swap of identities. Identities need colours: a track blind too long, or impure too often (a
glare took it), loses its identity.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from observer.blink import CONFLICT_COST, SLIP_COST, fit_code, run_cost
from observer.track_state import CODE_STATE, RING, FloatArray, IntArray

if TYPE_CHECKING:
    from observer.tracker import IdentityTracker


def verify(tr: IdentityTracker, closed: IntArray) -> None:
    """Check each identified track's completed run, and every identified track's run in progress."""
    p = tr.params
    b = p.blink
    T = tr.table
    r_side, r_dur, n_runs = T.r_side, T.r_dur, T.n_runs
    for r in closed[T.code[closed] >= 0].tolist():
        row = int(r)
        k = int(T.code[row])
        at = (int(n_runs[row]) - 1) % RING
        dur = float(r_dur[row, at])
        if not dur > 0:  # its end or start was not seen
            continue
        cost = run_cost(int(r_side[row, at]), dur, int(tr.code_blue[k]), int(tr.code_green[k]),
                        float(T.rate[row]), float(T.offset[row]), b)
        risky = T.risk[row] > 0
        T.risk[row] = max(0, int(T.risk[row]) - 1)
        if cost == 0:
            T.strikes[row] = max(0, int(T.strikes[row]) - 1)
            T.doubt[row] = False
            if n_runs[row] % 4 == 0:  # follow the LED's clock and colours
                sides, durs = tr.last_runs(row, limit=b.max_runs)
                fit = fit_code(sides.tolist(), durs.tolist(), int(tr.code_blue[k]), int(tr.code_green[k]), b)
                if fit is not None:
                    T.rate[row], T.offset[row] = fit
        else:
            T.strikes[row] += cost
            tr.counters["slips"] += int(cost == SLIP_COST)
            T.doubt[row] = cost >= CONFLICT_COST or risky
        if T.strikes[row] >= (2 if risky else p.release_strikes):
            tr.release(row)
    ident = np.flatnonzero((T.code >= 0) & np.isfinite(T.run_start) & T.run_clean & (T.unseen == 0))
    if len(ident) == 0:
        return
    codes = T.code[ident]
    length = np.where(T.side[ident] > 0, tr.code_blue[codes], tr.code_green[codes]) / T.rate[ident]
    elapsed = tr.slot + 0.5 - T.run_start[ident]  # this frame seen as the run's colour or not: at least
    overdue = elapsed > length + SLIP_COST + b.duration_tol
    T.doubt[ident[overdue]] = True
    for row in ident[elapsed > length + 2.0 + b.duration_tol]:
        tr.release(int(row))
    # a light seen in more frames since its latest switch than its code's longest run (and a few
    # frames of slack) is not that robot's LED (a glare that took its track)
    ident = np.flatnonzero(T.code >= 0)
    codes = T.code[ident]
    longest = np.maximum(tr.code_blue[codes], tr.code_green[codes]) / T.rate[ident]
    for row in ident[T.steady[ident] > longest + p.max_missed_identified].tolist():
        tr.release(int(row))


def check_colours(tr: IdentityTracker, rows: IntArray, near: npt.NDArray[np.bool_], expected: FloatArray) -> None:
    """This frame's colours against what each identified light's code is sure of.

    A pure colour the code rules out withholds the id at once (a swap shows here first). After a
    close encounter it is first explained by a swap of identities with a light that passed close
    by (each then shows what the other's code says); failing that, a second contradiction
    releases the id. An id unconfirmed since an encounter is shown again once its light, clear of
    others, shows the colour its code is sure of and no identified light near it shows the same.
    """
    p = tr.params
    T = tr.table
    if len(rows) == 0:
        return
    share = T.share[rows]
    with np.errstate(invalid="ignore"):
        sure = np.isfinite(expected) & np.isfinite(share)
        wrong = sure & (np.abs(share - expected) >= 1.0 - p.pure_share)
        right = sure & (np.abs(share - expected) <= p.pure_share)
    for row in rows[wrong].tolist():
        if T.code[row] < 0:
            continue  # released by a swap already handled
        T.doubt[row] = True
        T.confirming[row] = 0
        if T.risk[row] > 0 and not swap_back(tr, row, rows):
            T.strikes[row] += 1
            if T.strikes[row] >= 2:
                tr.release(row)
    waiting = rows[right & T.unconfirmed[rows] & ~near[rows]]
    for row in waiting.tolist():
        d = np.hypot(T.x[rows, 0] - T.x[row, 0], T.x[rows, 1] - T.x[row, 1])
        others = rows[(d <= 3.0 * p.crowd_px) & (rows != row) & (T.code[rows] >= 0)]
        same = np.isfinite(T.share[others]) & ((T.share[others] >= 0.5) == (T.share[row] >= 0.5))
        if not same.any():
            T.confirming[row] += 1  # one frame of a colour only its own code explains: a coin toss; a few, not
            if T.confirming[row] >= p.confirm_frames:
                T.unconfirmed[row] = False


def swap_back(tr: IdentityTracker, row: int, rows: IntArray) -> bool:
    """Swap the identities of ``row`` and an identified light that passed close by when that explains
    both lights' colours this frame; True when swapped."""
    p = tr.params
    T = tr.table
    d = np.hypot(T.x[rows, 0] - T.x[row, 0], T.x[rows, 1] - T.x[row, 1])
    partners = rows[(d <= 3.0 * p.crowd_px) & (rows != row) & (T.code[rows] >= 0) & (T.risk[rows] > 0)]
    pair = np.zeros(2, dtype=np.int64)
    for other in partners.tolist():
        pair[:] = (row, other)
        tr.swap_identity(row, other, CODE_STATE)
        expected = tr.expected_share(pair)
        share = T.share[pair]
        with np.errstate(invalid="ignore"):
            seen = np.isfinite(expected) & np.isfinite(share)
            agree = seen & (np.abs(share - expected) <= p.pure_share)
            clash = seen & (np.abs(share - expected) >= 1.0 - p.pure_share)
        if agree.any() and not clash.any():
            T.doubt[pair] = False
            T.strikes[pair] = 0
            T.unconfirmed[pair] = False  # the swap explains what each light shows: both are known again
            tr.counters["swaps_corrected"] += 1
            return True
        tr.swap_identity(row, other, CODE_STATE)  # it does not: undo
    return False


def check_blind_and_impure(tr: IdentityTracker) -> None:
    """Identities need colours. An identified track seen for ``max_blind_frames`` without a colour
    it could use (merged with other lights), or whose light shows no pure colour in most of its
    last frames (more than one per switch its code can make in them, and one more: a glare that
    took it over, a lamp) loses its identity; two impure frames in a row withhold it until a pure
    one (a real LED mixes at most one frame per switch, but a drop at a switch can make two)."""
    p = tr.params
    T = tr.table
    ident = np.flatnonzero(T.code >= 0)
    if len(ident) == 0:
        return
    blind = ident[(T.unseen[ident] > p.max_blind_frames) & (T.missed[ident] == 0)]
    w = p.window
    last = (tr.slot - np.arange(p.impure_frames)) % w
    recent = T.share_hist.take(ident, axis=0).take(last, axis=1)
    with np.errstate(invalid="ignore"):
        impure = np.isfinite(recent) & (recent > p.pure_share) & (recent < 1.0 - p.pure_share)
    with np.errstate(invalid="ignore"):
        pure_now = np.isfinite(recent[:, 0]) & ~impure[:, 0]
    T.hazy[ident[pure_now]] = False
    T.hazy[ident[impure[:, 0] & impure[:, 1]]] = True
    # at most one mixed frame per switch of the code, one more for a slip
    codes = T.code[ident]
    switches = np.ceil(p.impure_frames / np.minimum(tr.code_blue[codes], tr.code_green[codes]))
    glare = ident[impure.sum(axis=1) > switches + 1]
    for row in {*blind.tolist(), *glare.tolist()}:
        if T.code[row] >= 0:
            tr.release(int(row))
