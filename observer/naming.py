"""Naming lights: identification of candidates by their runs, and re-identification of lost robots.

Functions of an ``IdentityTracker`` (``observer.tracker``), run once a frame on the candidates
that completed a run:

- ``identify``: a candidate whose last complete runs span at least ``blink.min_span`` frames (and
  ``blink.min_runs`` runs, both colours), whose light is LED-like (most frames a pure colour:
  lamps and reflections are not), is named by the one code its runs fit: every run agreeing, at
  most one slipped (a dropped or doubled frame) when there are more runs than the minimum, at a
  rate within ``blink.max_rate_error``, and every other code at least two slips dearer. A code held
  by another track is never taken, nor one whose robot was surely seen elsewhere while this light
  was there.
- ``reacquire``: a lost robot is remembered for ``lost_memory_s`` with its code and where it was;
  a candidate that appeared since or once had an identity (not a light seen all along and never
  named), within reach (``reacquire_radius_m`` plus ``max_speed_mps`` times the time lost), whose
  latest ``blink.reacquire_runs`` runs fit that code and no other free code as well, takes the
  identity back; a light that appeared only since the loss (back from behind something) needs only
  ``blink.return_runs`` when those already single the code out. An identity unconfirmed since a
  close encounter counts as lost there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from observer.blink import SLIP_COST, RunMatch, best_code, match_runs
from observer.track_state import IntArray, LostRobot

if TYPE_CHECKING:
    from observer.tracker import IdentityTracker


def identify(tr: IdentityTracker, cand: IntArray) -> None:
    """Name candidates whose runs fit one free code unambiguously: the latest runs spanning
    ``min_span`` frames (``min_runs`` of them at least, both colours) at no cost; or, failing
    that, all its latest runs (up to ``max_runs``, at least ``min_runs + 1``) with one slip at
    most (a frame dropped or doubled inside the shortest span would otherwise hold the name back
    until that run is out of it), every other code at least 2 dearer either way."""
    b = tr.params.blink
    T = tr.table
    cand = cand[(T.code[cand] < 0) & (T.n_runs[cand] >= b.min_runs)]
    if len(cand) == 0:
        return
    cand = cand[led_like(tr, cand)]
    held = tr.held_codes()
    for r in cand.tolist():
        row = int(r)
        free = ~held & ~seen_elsewhere(tr, row)
        sides, durs = tr.last_runs(row, span=b.min_span)
        if len(durs) < b.min_runs or float(durs.sum()) < b.min_span or len(set(sides.tolist())) < 2:
            continue
        m = match_runs(sides, durs, tr.code_blue, tr.code_green, b)
        k = best_code(m, free, max_cost=SLIP_COST if len(durs) >= b.min_runs + 1 else 0)
        if k is None:
            more_sides, more = tr.last_runs(row, limit=b.max_runs)
            if len(more) <= len(durs) or len(more) < b.min_runs + 1:
                continue
            sides, durs = more_sides, more
            m = match_runs(sides, durs, tr.code_blue, tr.code_green, b)
            k = best_code(m, free, max_cost=SLIP_COST)
            if k is None:
                continue
        tr.claim(row, k, float(m.rate[k]), float(m.offset[k]), 1.0 - float(m.cost[k]) / len(durs))
        held[k] = True
        tr.counters["identifications"] += 1


def seen_elsewhere(tr: IdentityTracker, row: int) -> npt.NDArray[np.bool_]:
    """Codes whose robot was seen surely elsewhere while this light was already seen: not this
    light's (one robot, one light). Known while the lost robot is remembered."""
    out = np.zeros(len(tr.codes), dtype=bool)
    birth = int(tr.table.birth[row])
    for k, rec in tr.lost.items():
        if birth < rec.sure_slot - tr.params.max_missed_identified:
            out[k] = True
    return out


def reacquire(tr: IdentityTracker, cand: IntArray) -> None:
    """Give lost robots their identity back: a candidate near where one was lost whose first runs
    fit its code and no other free code as well. An identity held by a track unconfirmed since a
    close encounter counts as lost there too: a candidate that shows its code takes it over."""
    p = tr.params
    b = p.blink
    T = tr.table
    unsure = contested(tr)
    records = [*tr.lost.values(), *(rec for rec, _ in unsure)]
    holders = [-1] * len(tr.lost) + [int(T.uid[row]) for _, row in unsure]
    xy = tr.plane.to_world(T.seen_uv[cand])
    free = ~tr.held_codes()
    claims: dict[int, list[int]] = {}
    for i, row in enumerate(cand):
        matches: dict[int, RunMatch | None] = {}
        for j, rec in enumerate(records):
            if T.birth[row] < rec.slot - p.max_missed_identified and T.identified_slot[row] < 0:
                continue  # a light seen all along while the robot was tracked elsewhere is not a robot
            reach = p.reacquire_radius_m + p.max_speed_mps * max(0.0, (tr.t or 0.0) - rec.t)
            if math.hypot(xy[i, 0] - rec.xy[0], xy[i, 1] - rec.xy[1]) > reach:
                continue
            # a light that appeared since the robot was lost (back from behind something) may show its
            # code in fewer runs than one that may be the other robot's of a close encounter
            fresh = holders[j] < 0 and T.birth[row] >= rec.slot
            for need in dict.fromkeys((b.return_runs, b.reacquire_runs) if fresh else (b.reacquire_runs,)):
                if need not in matches:
                    matches[need] = latest_match(tr, int(row), need)
                if shows_code(matches[need], rec.code, free):
                    claims.setdefault(j, []).append(int(row))
                    break
    taken: set[int] = set()
    for j, rows in claims.items():
        rec = records[j]
        if len(rows) != 1 or rows[0] in taken:
            continue  # two candidates for one robot: wait until one of them is sure
        if holders[j] < 0:
            if rec.code not in tr.lost:
                continue
        else:  # take it from the unconfirmed track, if that still holds it
            held = np.flatnonzero((T.uid == holders[j]) & (T.code == rec.code) & T.unconfirmed)
            if len(held) == 0:
                continue
            tr.drop_identity(int(held[0]))
        taken.add(rows[0])
        tr.claim(rows[0], rec.code, rec.rate, rec.offset, 1.0)
        tr.counters["reacquisitions"] += 1


def latest_match(tr: IdentityTracker, row: int, runs: int) -> RunMatch | None:
    """Every code against a track's latest ``runs`` complete runs (both colours from two runs on);
    None when it has fewer. Its latest runs only: the first ones back may be cut short by the edge
    of what hid it."""
    b = tr.params.blink
    sides, durs = tr.last_runs(row, limit=runs)
    if len(durs) < runs or len(set(sides.tolist())) < min(2, runs):
        return None
    return match_runs(sides, durs, tr.code_blue, tr.code_green, b)


def shows_code(m: RunMatch | None, code: int, free: npt.NDArray[np.bool_]) -> bool:
    """Runs that fit ``code`` exactly and every other free code at least one slip worse."""
    if m is None:
        return False
    allowed = np.zeros(len(free), dtype=bool)
    allowed[code] = True
    return best_code(m, allowed | ~free, max_cost=0, margin=1) == code and int(m.cost[code]) == 0


def contested(tr: IdentityTracker) -> list[tuple[LostRobot, int]]:
    """Identities whose track is unconfirmed since a close encounter, as robots lost at that
    encounter (the track may have followed the other robot's light away): each with its row.
    Where the encounter was is not kept: the reach counts from where the track is now, twice
    over (both lights moved apart since)."""
    T = tr.table
    out = []
    for row in np.flatnonzero(T.unconfirmed & (T.code >= 0)).tolist():
        elapsed = max(0.0, (tr.t or 0.0) - float(T.met_t[row]))
        uv = (float(T.x[row, 0]), float(T.x[row, 1]))
        xy = tr.plane.to_world(np.array([uv]))[0]
        rec = LostRobot(code=int(T.code[row]), rate=float(T.rate[row]), offset=float(T.offset[row]),
                        slot=int(T.met_slot[row]), t=(tr.t or 0.0) - 2.0 * elapsed, uv=uv,
                        xy=(float(xy[0]), float(xy[1])))
        out.append((rec, row))
    return out


def led_like(tr: IdentityTracker, rows: IntArray) -> npt.NDArray[np.bool_]:
    """Lights that show a pure colour in most of the frames they were seen in."""
    p = tr.params
    h = tr.table.share_hist[rows]
    seen = np.isfinite(h)
    with np.errstate(invalid="ignore"):
        pure = seen & ((h <= p.pure_share) | (h >= 1.0 - p.pure_share))
    return np.asarray(pure.sum(axis=1) >= p.min_pure_fraction * np.maximum(seen.sum(axis=1), 1))
