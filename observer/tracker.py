"""Tracks of bright spots, identified by their LEDs' blink codes: association, runs, identity, one online loop.

Pure: spots (centres, colour logits) and a time in, track state out; no image, no I/O.
Every frame:

1. **Association.** Every track predicts its position with its Kalman filter (``kalman``, time
   in seconds); each spot extends at most one track and each track takes at most one spot, by
   optimal assignment of distances within each track's gate (a few sigmas of its predicted
   position, within [gate_px, max_gate_px]). An identified track whose code predicts a pure
   colour this frame pays for a spot of the other colour, so two robots passing close keep their
   own lights. A track without a spot coasts for ``max_missed_*`` frames; a spot without a track
   starts a new candidate.
2. **Runs** (``blink``). Each spot's colour becomes a blue share in [0, 1]; each track measures
   the switches of its light to a fraction of a frame and the runs between them (durations in
   frames, robust to the LED's own clock, a sub-frame phase and mixed frames).
3. **Identification.** A candidate whose last complete runs span at least ``blink.min_span``
   frames (and ``blink.min_runs`` runs, both colours), whose light is LED-like (most frames a
   pure colour: lamps and reflections are not), is named by the one key its runs fit: every run
   agreeing, at most one slipped (a dropped or doubled frame) when there are more runs than the
   minimum, at a rate within ``blink.max_rate_error``, and every other key at least two slips
   dearer. A key held by another track is never taken.
4. **Continuous re-verification.** An identified track checks every run it completes against its
   key at its own measured rate: a slip costs a strike, a conflict three; three strikes release
   the identity (a swap, a wrong identity) and the robot is remembered as lost. A run that
   outlasts its key is overdue: the track stops reporting its id at once (``doubt``) and releases
   it if the run goes on a frame more.
5. **Re-identification.** A lost robot is remembered for ``lost_memory_s`` with its key and where
   it was. A candidate that appeared since or once had an identity (not a light seen all along
   and never named), within reach
   (``reacquire_radius_m`` plus ``max_speed_mps`` times the time lost), whose latest
   ``blink.reacquire_runs`` runs fit that key and no other free key as well, takes the identity
   back.

No identity ever goes to a light whose runs fit no key: a steady lamp has no switches, a
reflection no pure colours, a light blinking a foreign rhythm conflicts or slips at every run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment  # type: ignore[import-untyped]
from scipy.spatial.distance import cdist  # type: ignore[import-untyped]

from observer import kalman
from observer.blink import (
    CONFLICT_COST,
    SLIP_COST,
    BlinkParams,
    ShareScale,
    best_key,
    fit_key,
    match_runs,
    run_cost,
    switch_time,
)
from observer.image_plane import ImagePlane
from observer.keys import Key
from swarm.camera import CameraInfo
from swarm.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
I8Array = npt.NDArray[np.int8]
_FAR = 1e9
RING = 32  # completed runs kept per track
LEVEL_EVERY = 4  # frames between refreshes of the lights' colour levels
# what a track knows of its light's code: the run in progress and the runs before. Through a close
# encounter (the light's colour unused) it is the code of the light the track had before: a swap of
# lights found afterwards swaps it with the identity
CODE_STATE = ("side", "run_start", "run_clean", "prev_share", "prev_slot", "unseen", "steady", "r_side", "r_dur",
              "n_runs", "fresh_run")


@dataclass(frozen=True)
class TrackerParams:
    """Tuning of the identifying tracker. Frame counts are camera frames; times are seconds."""

    window: int = 48  # frames of colour share kept per track (LED-likeness, the page's code strip)
    pure_share: float = 0.25  # a frame is a pure colour when its blue share is within this of 0 or 1
    min_pure_fraction: float = 0.5  # an LED shows a pure colour in at least this share of its frames
    gate_px: float = 6.0  # smallest association gate (pixels)
    max_gate_px: float = 16.0  # largest association gate (pixels)
    gate_sigmas: float = 4.0  # gate in predicted-position sigmas, between the two
    crowd_px: float = 12.0  # tracks this close may swap lights: their identities need confirming
    colour_crowd_px: float = 7.0  # a spot with another within this many pixels: its colour is not used
    confirm_frames: int = 3  # frames of a colour only its code explains that confirm an id after an encounter
    swap_margin_px: float = 3.0  # two close tracks whose spots swapped cost less more than this: ambiguous
    colour_cost_px: float = 8.0  # what a spot of the wrong colour costs an identified track (pixels)
    max_missed_candidate: int = 10  # frames a candidate is kept alive without a spot
    max_missed_identified: int = 15  # frames an identified track coasts before its robot is lost
    max_blind_frames: int = 20  # frames an identified track may go seen without a usable colour (merged lights)
    impure_frames: int = 6  # an identified light impure in more of its last this many frames than its key explains
    #   (one per switch, plus one) is lost
    release_strikes: int = 4  # strikes (slip 1, conflict 3, each agreeing run takes one off) that release
    risk_runs: int = 2  # runs checked strictly after a close encounter: a slip casts doubt, 2 strikes release
    reacquire_radius_m: float = 0.15  # reach around where a robot was lost, plus max speed x time
    lost_memory_s: float = 30.0  # how long a lost robot is remembered
    max_speed_mps: float = 0.6  # robots' top speed, for the reach of re-identification
    accel_sigma_mps2: float = 1.0  # Kalman process noise (white acceleration)
    meas_sigma_px: float = 0.5  # spot centre noise
    init_speed_mps: float = 0.3  # velocity uncertainty of a new track
    max_tracks: int = 512  # no new candidates beyond this many tracks
    blink: BlinkParams = field(default_factory=BlinkParams)

    def __post_init__(self) -> None:
        if self.window < 8:
            raise ConfigError(f"window must be >= 8 frames, got {self.window}")
        if not 0.0 < self.pure_share < 0.5:
            raise ConfigError(f"pure_share must be in (0, 0.5), got {self.pure_share}")
        if not 0.0 <= self.min_pure_fraction <= 1.0:
            raise ConfigError(f"min_pure_fraction must be in [0, 1], got {self.min_pure_fraction}")
        if not 0 < self.gate_px <= self.max_gate_px:
            raise ConfigError(f"need 0 < gate_px <= max_gate_px, got {self.gate_px}, {self.max_gate_px}")
        if self.release_strikes < 1:
            raise ConfigError(f"release_strikes must be >= 1, got {self.release_strikes}")
        if self.max_missed_identified < 0 or self.max_missed_candidate < 0:
            raise ConfigError("max_missed_* must be >= 0 frames")


@dataclass
class LostRobot:
    """An identified robot that is not tracked now: its key, rate, where and when it was last seen."""

    key: int
    rate: float
    offset: float
    slot: int
    t: float
    uv: tuple[float, float]
    xy: tuple[float, float]
    sure_slot: int = -1  # the last frame its light was seen with its identity sure (confirmed, no doubt)


# per-track arrays: name -> (trailing shape, dtype); rows are tracks
def _fields(window: int) -> dict[str, tuple[tuple[int, ...], Any]]:
    return {
        "uid": ((), np.int64), "x": ((4,), np.float64), "P": ((3,), np.float64),
        "share_hist": ((window,), np.float32),  # blue share per frame, NaN unseen
        "logit_hist": ((window,), np.float32),  # colour logit per frame, NaN unseen
        "level_blue": ((), np.float64), "level_green": ((), np.float64),  # its pure colours' logits (_levels)
        "birth": ((), np.int64), "missed": ((), np.int64), "hits": ((), np.int64),
        "key": ((), np.int64), "rate": ((), np.float64), "offset": ((), np.float64), "strikes": ((), np.int64),
        "doubt": ((), np.bool_), "risk": ((), np.int64), "unconfirmed": ((), np.bool_), "confirming": ((), np.int64),
        "coasted": ((), np.bool_),  # unconfirmed, and never moved since by a spot that may be another's
        "met_slot": ((), np.int64), "met_t": ((), np.float64),  # its latest close encounter's frame and time
        "sure_slot": ((), np.int64),  # the last frame it was seen identified, confirmed and not in doubt
        "hazy": ((), np.bool_),  # its last two frames impure: withheld until a pure one
        "share": ((), np.float64), "logit": ((), np.float64), "bgr": ((3,), np.float64),
        "corr": ((), np.float64), "seen_uv": ((2,), np.float64), "identified_slot": ((), np.int64),
        # the run being seen: its colour (+1 / -1, 0 none yet), the switch that began it (slot
        # time, NaN unknown), whether every frame of it was seen but single misses
        "side": ((), np.int8), "run_start": ((), np.float64), "run_clean": ((), np.bool_),
        "prev_share": ((), np.float64), "prev_slot": ((), np.int64), "unseen": ((), np.int64),
        "steady": ((), np.int64),  # frames of usable colour since the latest switch seen
        # completed runs, a ring: colour, duration (frames, NaN unknown), end switch time
        "r_side": ((RING,), np.int8), "r_dur": ((RING,), np.float64), "n_runs": ((), np.int64),
        "fresh_run": ((), np.int64),  # runs before this one do not count for a new identity (a release)
    }


@dataclass
class TrackTable:
    """Struct of arrays, one row per live track (rows are renumbered when tracks are dropped)."""

    window: int
    arrays: dict[str, npt.NDArray[Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, (shape, dtype) in _fields(self.window).items():
            self.arrays[name] = np.zeros((0, *shape), dtype=dtype)
        self._publish()

    def _publish(self) -> None:
        # each array also as a plain attribute: read on every line of the tracker, so not through __getattr__
        self.__dict__.update(self.arrays)

    def __len__(self) -> int:
        return len(self.arrays["uid"])

    def __getattr__(self, name: str) -> npt.NDArray[Any]:  # (for the type checker; attributes are published)
        arrays = self.__dict__.get("arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def keep(self, mask: npt.NDArray[np.bool_]) -> None:
        for name in self.arrays:
            self.arrays[name] = self.arrays[name][mask]
        self._publish()

    def append(self, **columns: npt.ArrayLike) -> None:
        n = len(np.asarray(next(iter(columns.values()))))
        for name, arr in self.arrays.items():
            new = columns.get(name)
            if new is None:
                block = np.zeros((n, *arr.shape[1:]), dtype=arr.dtype)
            else:
                block = np.asarray(new, dtype=arr.dtype).reshape(n, *arr.shape[1:])
            self.arrays[name] = np.concatenate([arr, block])
        self._publish()


class IdentityTracker:
    """Multi-target tracking and blink-code identification of LED spots (see the module docstring)."""

    def __init__(self, *, keys: Sequence[Key], H_image_to_world: npt.ArrayLike, px_per_m: float,
                 params: TrackerParams = TrackerParams(), scale: ShareScale | None = None,
                 lens: CameraInfo | None = None) -> None:
        if not keys:
            raise ConfigError("the tracker needs at least one key")
        if not px_per_m > 0:
            raise ConfigError(f"px_per_m must be positive, got {px_per_m}")
        self.keys = list(keys)
        self.params = params
        self.scale = scale or ShareScale()
        self.plane = ImagePlane(H_image_to_world=np.asarray(H_image_to_world, dtype=np.float64), lens=lens)
        self.px_per_m = px_per_m
        self.key_blue = np.array([k.blue for k in keys], dtype=np.int64)
        self.key_green = np.array([k.green for k in keys], dtype=np.int64)
        self.key_period = self.key_blue + self.key_green
        self.table = TrackTable(params.window)
        self.lost: dict[int, LostRobot] = {}
        self.slot = -1
        self.t: float | None = None
        self._next_uid = 1
        self.q = (params.accel_sigma_mps2 * px_per_m) ** 2
        self.r = params.meas_sigma_px**2
        self.counters: dict[str, int] = {
            "frames": 0, "spots": 0, "tracks_started": 0, "identifications": 0, "reacquisitions": 0,
            "releases": 0, "robots_lost": 0, "candidates_dropped": 0, "runs": 0, "slips": 0, "swaps_corrected": 0,
        }

    def set_homography(self, H_image_to_world: npt.ArrayLike, px_per_m: float) -> None:
        """A new H_image_to_world and image scale (recalibration); tracks, in pixels, carry over."""
        if not px_per_m > 0:
            raise ConfigError(f"px_per_m must be positive, got {px_per_m}")
        self.plane = self.plane.with_homography(H_image_to_world)
        self.px_per_m = px_per_m
        self.q = (self.params.accel_sigma_mps2 * px_per_m) ** 2

    # --- the step -------------------------------------------------------------------------------

    def step(self, t: float, gap: int, uv: npt.ArrayLike, logits: npt.ArrayLike, bgr: npt.ArrayLike) -> None:
        """One frame at time ``t`` (s), ``gap`` camera frames after the previous one (more than 1:
        frames known to be missing): spot centres ``uv`` (M, 2), the colour classifier's logits
        (M,) (> 0 blue), mean colours ``bgr`` (M, 3)."""
        p = self.params
        T = self.table
        z = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        logit = np.asarray(logits, dtype=np.float64).reshape(-1)
        col_bgr = np.asarray(bgr, dtype=np.float64).reshape(-1, 3)
        beta = self.scale.share(logit)
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        self.t = t
        gap = 1 if self.slot < 0 else max(1, int(gap))
        self.slot += gap
        self.counters["frames"] += 1
        self.counters["spots"] += len(z)
        kalman.predict(T.x, T.P, dt, self.q)
        expected = self._expected_share(np.arange(len(T)))  # what each code is sure of this frame (before its runs)
        rows, cols = self._associate(z, beta, expected)
        crowded = self._crowded(z)
        near = self._near_other_track()
        ambiguous = self._ambiguous(rows, cols, z, near)
        merged, shared = self._merged(rows, cols, z, near)
        # a light two robots share (their spots merged as they pass) is at neither: both go on by their
        # own motion until the lights part, so each takes its own light again
        one_of_two = np.isin(cols, shared)
        kalman.update(T.x, T.P, rows[~one_of_two], z[cols[~one_of_two]], self.r)
        T.missed[:] += 1
        T.missed[rows] = 0
        T.missed[merged] = 0  # seen, in the light it shares
        T.risk[merged] = p.risk_runs
        T.hits[rows] += 1
        # a robot passing close by may have taken this track's light: its id waits for colours that say whose
        newly = ambiguous & (T.key >= 0) & ~T.unconfirmed
        T.unconfirmed[ambiguous & (T.key >= 0)] = True
        T.met_slot[ambiguous] = self.slot
        T.met_t[ambiguous] = t
        T.confirming[ambiguous] = 0
        T.coasted[newly] = True  # so far it went on by its own motion...
        moved = np.zeros(len(T), dtype=bool)
        moved[rows[~one_of_two]] = True
        T.coasted[ambiguous & moved] = False  # ...until a spot that may be the other robot's moved it
        T.logit[rows] = logit[cols]
        col = self.slot % p.window
        if gap > 1:
            for s in range(self.slot - min(gap, p.window) + 1, self.slot):
                T.share_hist[:, s % p.window] = np.nan
                T.logit_hist[:, s % p.window] = np.nan
        # a light with another one close by shows a mixture of both: its colour says nothing this frame
        # (nor of the light's own levels)
        clear = ~crowded[cols] & ~ambiguous[rows]
        T.logit_hist[:, col] = np.nan
        T.logit_hist[rows[clear], col] = logit[cols[clear]]
        T.share[:] = np.nan
        if self.slot % LEVEL_EVERY == 0:
            self._levels()
        T.share[rows] = np.clip((logit[cols] - T.level_green[rows]) / (T.level_blue[rows] - T.level_green[rows]), 0, 1)
        rows_c, cols_c = rows[clear], cols[clear]
        T.bgr[rows] = col_bgr[cols]
        T.seen_uv[rows] = z[cols]
        T.share_hist[:, col] = T.share
        T.share_hist[rows[~clear], col] = np.nan
        self._learn_scale(rows_c, expected[rows_c])
        self._check_colours(rows_c, near, expected[rows_c])
        closed = self._runs(rows_c, T.share[rows_c], gap - 1)
        del cols_c
        self._verify(closed)
        self._check_blind_and_impure()
        T.sure_slot[(T.missed == 0) & (T.key >= 0) & ~T.unconfirmed & ~T.doubt & ~T.hazy] = self.slot
        just = np.zeros(len(T), dtype=bool)  # a candidate's evidence changes only when it completes a run
        just[closed] = True
        kept = self._drop()
        if kept is not None:  # rows renumbered
            just = just[kept]
        new = np.ones(len(z), dtype=bool)
        new[cols] = False
        self._start(z[new], beta[new], logit[new], col_bgr[new])
        self._expire_lost()
        just = np.concatenate([just, np.zeros(len(T) - len(just), dtype=bool)])  # new tracks closed nothing
        cand = np.flatnonzero((T.key < 0) & (T.missed == 0) & just)
        if len(cand) and (self.lost or (T.unconfirmed & (T.key >= 0)).any()):
            self._reacquire(cand)
        self._identify(cand)

    def _near_other_track(self) -> npt.NDArray[np.bool_]:
        """Tracks whose predicted position is within ``crowd_px`` of another's: their lights may have
        merged into one spot."""
        T = self.table
        if len(T) < 2:
            return np.zeros(len(T), dtype=bool)
        d = cdist(T.x[:, :2], T.x[:, :2])
        np.fill_diagonal(d, np.inf)
        d[:, (T.key < 0) & (T.missed > 0)] = np.inf  # a candidate that lost its light is no other light
        return np.asarray(d.min(axis=1) <= self.params.crowd_px)

    def _ambiguous(self, rows: IntArray, cols: IntArray, z: FloatArray, near: npt.NDArray[np.bool_]
                   ) -> npt.NDArray[np.bool_]:
        """Tracks near another whose spots could as well be the other way round: either of the two took
        no spot (merged lights), or swapping their spots costs less than ``swap_margin_px`` more."""
        T = self.table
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
            out[i] = swapped - here < self.params.swap_margin_px
            if (T.unconfirmed[i] and T.coasted[i] and T.coasted[j] and here <= self.params.gate_px
                    and swapped - here >= self.params.crowd_px):
                # both went on by their own motion through a merge, and the lights parted each where its
                # own track's motion said: no swap (a pair that kept two spots may have swapped them)
                T.unconfirmed[i] = False
        return out

    def _merged(self, rows: IntArray, cols: IntArray, z: FloatArray, near: npt.NDArray[np.bool_]
                ) -> tuple[IntArray, IntArray]:
        """Identified tracks that took no spot but lie, near another track, within ``crowd_px`` of a
        spot another track took: two robots' lights merged into one spot as they pass (its centre
        lies between the two). Returns those rows and the spot each shares."""
        T = self.table
        empty = np.zeros(0, dtype=np.int64)
        took = np.zeros(len(T), dtype=bool)
        took[rows] = True
        lonely = np.flatnonzero(~took & near & (T.key >= 0))
        if len(lonely) == 0 or len(rows) == 0:
            return empty, empty
        d = cdist(T.x[lonely, :2], z[cols])
        ok = d.min(axis=1) <= self.params.crowd_px
        return lonely[ok].astype(np.int64), cols[d.argmin(axis=1)[ok]].astype(np.int64)

    def _crowded(self, z: FloatArray) -> npt.NDArray[np.bool_]:
        """Spots with another spot within ``colour_crowd_px``: two lights' cores overlap there."""
        if len(z) < 2:
            return np.zeros(len(z), dtype=bool)
        d = cdist(z, z)
        np.fill_diagonal(d, np.inf)
        return np.asarray(d.min(axis=1) <= self.params.colour_crowd_px)

    def _associate(self, z: FloatArray, beta: FloatArray, expected_all: FloatArray) -> tuple[IntArray, IntArray]:
        p = self.params
        T = self.table
        empty = np.zeros(0, dtype=np.int64)
        if len(T) == 0 or len(z) == 0:
            return empty, empty
        d = cdist(T.x[:, :2], z)
        gate = np.minimum(np.maximum(p.gate_sigmas * kalman.innovation_sigma(T.P, self.r), p.gate_px),
                          p.max_gate_px)
        allowed = d <= gate[:, None]
        # a track another light came near, or that picks up a light after coasting, may have
        # swapped: its next runs are checked strictly
        crowded = (d <= 2.0 * gate[:, None]).sum(axis=1) >= 2
        T.risk[crowded | ((T.missed >= 2) & allowed.any(axis=1))] = self.params.risk_runs
        any_row = allowed.any(axis=1)
        if not any_row.any():
            return empty, empty
        ri = np.flatnonzero(any_row)
        ci = np.flatnonzero(allowed.any(axis=0))
        sub_allowed = allowed.take(ri, axis=0).take(ci, axis=1)  # (np.ix_ costs several times more)
        cost = d.take(ri, axis=0).take(ci, axis=1)
        expected = expected_all[ri]  # NaN where no colour is predicted with confidence
        sure = np.isfinite(expected)
        if sure.any():
            wrong = np.abs(beta[ci][None, :] - expected[:, None]) > 0.5 + p.pure_share
            cost = cost + np.where(sure[:, None] & wrong, p.colour_cost_px, 0.0)
        cost = np.where(sub_allowed, cost, _FAR)
        r_idx, c_idx = linear_sum_assignment(cost)
        ok = sub_allowed[r_idx, c_idx]
        return ri[r_idx[ok]].astype(np.int64), ci[c_idx[ok]].astype(np.int64)

    # --- runs -----------------------------------------------------------------------------------

    def _runs(self, rows: IntArray, beta: FloatArray, missing: int) -> IntArray:
        """Extend every track's current run with this frame's share; close the runs whose colour
        switched. Returns the rows that closed a run this frame."""
        T = self.table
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
        adjacent = T.prev_slot[rows] == self.slot - 1
        # two mixed frames in a row: an exposure of at most a frame mixes one frame per switch, so a frame
        # went missing at a switch (a drop the time stamps did not show) and the runs there are unknown
        pure = self.params.pure_share
        prev = T.prev_share[rows]
        blurred = adjacent & (beta > pure) & (beta < 1.0 - pure) & (prev > pure) & (prev < 1.0 - pure)
        broken |= blurred
        old_before = np.where(side > 0, prev, 1.0 - prev)
        old_now = np.where(side > 0, beta, 1.0 - beta)
        tsw = np.where(adjacent & ~blurred, switch_time(self.slot - 1, old_before, old_now), np.nan)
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
            self.counters["runs"] += len(c)
        same = rows[~first & ~changed]
        T.run_clean[same] &= ~broken[~first & ~changed]
        f = rows[first]
        T.side[f] = new_side[first]
        T.run_start[f] = np.nan
        T.run_clean[f] = True
        T.prev_share[rows] = beta
        T.prev_slot[rows] = self.slot
        T.unseen[rows] = 0
        T.steady[rows] += 1
        T.steady[c] = 0
        return c.astype(np.int64)

    def last_runs(self, row: int, *, span: float | None = None, limit: int = RING) -> tuple[I8Array, FloatArray]:
        """The track's latest consecutive complete runs, oldest first: colours (m,) and durations
        (m,), back to the first unknown duration, at most ``limit``, stopping once ``span``
        frames are covered."""
        T = self.table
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
            if span is not None and total >= span and len(sides) >= self.params.blink.min_runs:
                break
        return np.array(sides[::-1], dtype=np.int8), np.array(durs[::-1], dtype=np.float64)

    def _expected_share(self, rows: IntArray) -> FloatArray:
        """Blue share each identified row's code predicts now when sure (1 or 0), NaN elsewhere.

        The LED's place in its pattern, from the switch that began its current run, its colour and
        its rate, carried on through its key's runs (through frames whose colour was not used: two
        lights merged as robots pass); sure at least half a frame from the nearest switch (an
        exposure centred there does not straddle it; a frame and a half when frames went unseen since,
        as a dropped frame may have gone unnoticed), plus a hundredth of the frames since.
        """
        T = self.table
        out = np.full(len(rows), np.nan)
        ident = (T.key[rows] >= 0) & np.isfinite(T.run_start[rows]) & ~T.doubt[rows]
        if not ident.any():
            return out
        r = rows[ident]
        k = T.key[r]
        blue, period = self.key_blue[k], self.key_period[k]
        elapsed = self.slot - T.run_start[r]
        position = np.where(T.side[r] > 0, 0.0, blue) + elapsed * T.rate[r]  # LED frames
        m = np.mod(position, period)
        is_blue = m < blue
        to_switch = np.where(is_blue, np.minimum(m, blue - m), np.minimum(m - blue, period - m))
        # a frame or more unseen since that switch (a close encounter): a dropped frame may have gone unnoticed
        slack = np.where(T.run_clean[r] & (T.unseen[r] < 2), 0.5, 1.5) * T.rate[r]
        sure = to_switch >= slack + 0.01 * elapsed
        out[np.flatnonzero(ident)[sure]] = np.where(is_blue[sure], 1.0, 0.0)
        return out

    def _levels(self) -> None:
        """Each light's own pure-colour levels (its blue shares are measured between them): the 90th
        percentile of its logits above the scale's midpoint and the 10th below it (the scale's
        levels until a light has shown both colours a few times). Lights differ: distance, angle,
        the lens. Extreme percentiles, not medians: a short run's frames are often mixed, and mixed
        frames pulled a median towards the middle (measured: a (2, 2) LED at 15 fps read its blue
        runs 0.8 frame short). Refreshed every ``LEVEL_EVERY`` frames (levels change slowly)."""
        T = self.table
        h = T.logit_hist
        mid = 0.5 * (self.scale.blue + self.scale.green)
        with np.errstate(invalid="ignore"):
            blue = _row_percentile(np.where(h > mid, h, np.nan), 0.9, self.scale.blue)
            green = _row_percentile(np.where(h <= mid, h, np.nan), 0.1, self.scale.green)
        T.level_green[:] = green
        T.level_blue[:] = np.maximum(blue, green + 0.25 * (self.scale.blue - self.scale.green))

    def _learn_scale(self, rows: IntArray, expected: FloatArray) -> None:
        """The share scale's levels from identified lights mid-run (their colour is sure: ``expected``)."""
        T = self.table
        if len(rows) == 0:
            return
        blue = rows[expected == 1.0]
        green = rows[expected == 0.0]
        if len(blue) or len(green):
            self.scale.learn(T.logit[blue], T.logit[green])

    # --- identities ---------------------------------------------------------------------------

    def _verify(self, closed: IntArray) -> None:
        """Check each identified track's completed run, and every identified track's run in progress."""
        p = self.params
        b = p.blink
        T = self.table
        r_side, r_dur, n_runs = T.r_side, T.r_dur, T.n_runs
        for r in closed[T.key[closed] >= 0].tolist():
            row = int(r)
            k = int(T.key[row])
            at = (int(n_runs[row]) - 1) % RING
            dur = float(r_dur[row, at])
            if not dur > 0:  # its end or start was not seen
                continue
            cost = run_cost(int(r_side[row, at]), dur, int(self.key_blue[k]), int(self.key_green[k]),
                            float(T.rate[row]), float(T.offset[row]), b)
            risky = T.risk[row] > 0
            T.risk[row] = max(0, int(T.risk[row]) - 1)
            if cost == 0:
                T.strikes[row] = max(0, int(T.strikes[row]) - 1)
                T.doubt[row] = False
                if n_runs[row] % 4 == 0:  # follow the LED's clock and colours
                    sides, durs = self.last_runs(row, limit=b.max_runs)
                    fit = fit_key(sides.tolist(), durs.tolist(), int(self.key_blue[k]), int(self.key_green[k]), b)
                    if fit is not None:
                        T.rate[row], T.offset[row] = fit
            else:
                T.strikes[row] += cost
                self.counters["slips"] += int(cost == SLIP_COST)
                T.doubt[row] = cost >= CONFLICT_COST or risky
            if T.strikes[row] >= (2 if risky else p.release_strikes):
                self._release(row)
        ident = np.flatnonzero((T.key >= 0) & np.isfinite(T.run_start) & T.run_clean & (T.unseen == 0))
        if len(ident) == 0:
            return
        keys = T.key[ident]
        length = np.where(T.side[ident] > 0, self.key_blue[keys], self.key_green[keys]) / T.rate[ident]
        elapsed = self.slot + 0.5 - T.run_start[ident]  # this frame seen as the run's colour or not: at least
        overdue = elapsed > length + SLIP_COST + b.duration_tol
        T.doubt[ident[overdue]] = True
        for row in ident[elapsed > length + 2.0 + b.duration_tol]:
            self._release(int(row))
        # a light seen in more frames since its latest switch than its key's longest run (and a few
        # frames of slack) is not that robot's LED (a glare that took its track)
        ident = np.flatnonzero(T.key >= 0)
        keys = T.key[ident]
        longest = np.maximum(self.key_blue[keys], self.key_green[keys]) / T.rate[ident]
        for row in ident[T.steady[ident] > longest + p.max_missed_identified].tolist():
            self._release(int(row))

    def _check_colours(self, rows: IntArray, near: npt.NDArray[np.bool_], expected: FloatArray) -> None:
        """This frame's colours against what each identified light's code is sure of.

        A pure colour the code rules out withholds the id at once (a swap shows here first). After a
        close encounter it is first explained by a swap of identities with a light that passed close
        by (each then shows what the other's code says); failing that, a second contradiction
        releases the id. An id unconfirmed since an encounter is shown again once its light, clear of
        others, shows the colour its code is sure of and no identified light near it shows the same.
        """
        p = self.params
        T = self.table
        if len(rows) == 0:
            return
        share = T.share[rows]
        with np.errstate(invalid="ignore"):
            sure = np.isfinite(expected) & np.isfinite(share)
            wrong = sure & (np.abs(share - expected) >= 1.0 - p.pure_share)
            right = sure & (np.abs(share - expected) <= p.pure_share)
        for row in rows[wrong].tolist():
            if T.key[row] < 0:
                continue  # released by a swap already handled
            T.doubt[row] = True
            T.confirming[row] = 0
            if T.risk[row] > 0 and not self._swap_back(row, rows):
                T.strikes[row] += 1
                if T.strikes[row] >= 2:
                    self._release(row)
        waiting = rows[right & T.unconfirmed[rows] & ~near[rows]]
        for row in waiting.tolist():
            d = np.hypot(T.x[rows, 0] - T.x[row, 0], T.x[rows, 1] - T.x[row, 1])
            others = rows[(d <= 3.0 * p.crowd_px) & (rows != row) & (T.key[rows] >= 0)]
            same = np.isfinite(T.share[others]) & ((T.share[others] >= 0.5) == (T.share[row] >= 0.5))
            if not same.any():
                T.confirming[row] += 1  # one frame of a colour only its own code explains: a coin toss; a few, not
                if T.confirming[row] >= p.confirm_frames:
                    T.unconfirmed[row] = False

    def _swap_back(self, row: int, rows: IntArray) -> bool:
        """Swap the identities of ``row`` and an identified light that passed close by when that explains
        both lights' colours this frame; True when swapped."""
        p = self.params
        T = self.table
        d = np.hypot(T.x[rows, 0] - T.x[row, 0], T.x[rows, 1] - T.x[row, 1])
        partners = rows[(d <= 3.0 * p.crowd_px) & (rows != row) & (T.key[rows] >= 0) & (T.risk[rows] > 0)]
        pair = np.zeros(2, dtype=np.int64)
        for other in partners.tolist():
            pair[:] = (row, other)
            self._swap_identity(row, other, CODE_STATE)
            expected = self._expected_share(pair)
            share = T.share[pair]
            with np.errstate(invalid="ignore"):
                seen = np.isfinite(expected) & np.isfinite(share)
                agree = seen & (np.abs(share - expected) <= p.pure_share)
                clash = seen & (np.abs(share - expected) >= 1.0 - p.pure_share)
            if agree.any() and not clash.any():
                T.doubt[pair] = False
                T.strikes[pair] = 0
                T.unconfirmed[pair] = False  # the swap explains what each light shows: both are known again
                self.counters["swaps_corrected"] += 1
                return True
            self._swap_identity(row, other, CODE_STATE)  # it does not: undo
        return False

    def _swap_identity(self, a: int, b: int, extra: tuple[str, ...] = ()) -> None:
        """Swap two rows' identities (and the ``extra`` fields)."""
        T = self.table
        for name in ("key", "rate", "offset", "corr", "identified_slot", *extra):
            arr = T.arrays[name]
            arr[[a, b]] = arr[[b, a]]

    def _check_blind_and_impure(self) -> None:
        """Identities need colours. An identified track seen for ``max_blind_frames`` without a colour
        it could use (merged with other lights), or whose light shows no pure colour in most of its
        last frames (more than one per switch its key can make in them, and one more: a glare that
        took it over, a lamp) loses its identity; two impure frames in a row withhold it until a pure
        one (a real LED mixes at most one frame per switch, but a drop at a switch can make two)."""
        p = self.params
        T = self.table
        ident = np.flatnonzero(T.key >= 0)
        if len(ident) == 0:
            return
        blind = ident[(T.unseen[ident] > p.max_blind_frames) & (T.missed[ident] == 0)]
        w = p.window
        last = (self.slot - np.arange(p.impure_frames)) % w
        recent = T.share_hist.take(ident, axis=0).take(last, axis=1)
        with np.errstate(invalid="ignore"):
            impure = np.isfinite(recent) & (recent > p.pure_share) & (recent < 1.0 - p.pure_share)
        with np.errstate(invalid="ignore"):
            pure_now = np.isfinite(recent[:, 0]) & ~impure[:, 0]
        T.hazy[ident[pure_now]] = False
        T.hazy[ident[impure[:, 0] & impure[:, 1]]] = True
        # at most one mixed frame per switch of the key, one more for a slip
        keys = T.key[ident]
        switches = np.ceil(p.impure_frames / np.minimum(self.key_blue[keys], self.key_green[keys]))
        glare = ident[impure.sum(axis=1) > switches + 1]
        for row in {*blind.tolist(), *glare.tolist()}:
            if T.key[row] >= 0:
                self._release(int(row))

    def _release(self, row: int) -> None:
        """The track loses its identity; its robot is remembered as lost where the track last saw it."""
        self._remember(row)
        self._drop_identity(row)

    def _drop_identity(self, row: int) -> None:
        T = self.table
        T.key[row] = -1
        T.fresh_run[row] = T.n_runs[row]  # the runs that failed it may not name it again
        T.strikes[row] = 0
        T.doubt[row] = False
        self.counters["releases"] += 1

    def _remember(self, row: int) -> None:
        T = self.table
        uv = (float(T.seen_uv[row, 0]), float(T.seen_uv[row, 1]))
        xy = self.plane.to_world(np.array([uv]))[0]
        k = int(T.key[row])
        self.lost[k] = LostRobot(key=k, rate=float(T.rate[row]), offset=float(T.offset[row]), slot=self.slot,
                                 t=self.t or 0.0, uv=uv, xy=(float(xy[0]), float(xy[1])),
                                 sure_slot=int(T.sure_slot[row]))

    def _drop(self) -> npt.NDArray[np.bool_] | None:
        """Drop candidates and identified tracks missed too long; the mask of the rows kept, None if all."""
        p = self.params
        T = self.table
        cand_gone = (T.key < 0) & (T.missed > p.max_missed_candidate)
        ident_gone = (T.key >= 0) & (T.missed > p.max_missed_identified)
        for row in np.flatnonzero(ident_gone):
            self._remember(int(row))
            self.counters["robots_lost"] += 1
        self.counters["candidates_dropped"] += int(cand_gone.sum())
        gone = cand_gone | ident_gone
        if not gone.any():
            return None
        T.keep(~gone)
        return ~gone

    def _start(self, z: FloatArray, beta: FloatArray, logit: FloatArray, bgr: FloatArray) -> None:
        p = self.params
        T = self.table
        room = p.max_tracks - len(T)
        if len(z) == 0 or room <= 0:
            return
        z, beta, logit, bgr = z[:room], beta[:room], logit[:room], bgr[:room]
        m = len(z)
        x, P = kalman.initial_state(z, self.r, p.init_speed_mps * self.px_per_m)
        hist = np.full((m, p.window), np.nan, dtype=np.float32)
        hist[:, self.slot % p.window] = beta
        logit_hist = np.full((m, p.window), np.nan, dtype=np.float32)
        logit_hist[:, self.slot % p.window] = logit
        slot = np.full(m, self.slot, dtype=np.int64)
        T.append(uid=np.arange(self._next_uid, self._next_uid + m), x=x, P=P, share_hist=hist, logit_hist=logit_hist,
                 birth=slot,
                 hits=np.ones(m, dtype=np.int64), key=np.full(m, -1, dtype=np.int64), rate=np.ones(m),
                 share=beta, logit=logit, bgr=bgr, seen_uv=z, level_blue=np.full(m, self.scale.blue),
                 level_green=np.full(m, self.scale.green), identified_slot=np.full(m, -1, dtype=np.int64),
                 side=np.where(beta >= 0.5, 1, -1), run_start=np.full(m, np.nan), run_clean=np.ones(m, dtype=bool),
                 prev_share=beta, prev_slot=slot, r_dur=np.full((m, RING), np.nan))
        self._next_uid += m
        self.counters["tracks_started"] += m

    def _expire_lost(self) -> None:
        if self.t is None:
            return
        for k in [k for k, rec in self.lost.items() if self.t - rec.t > self.params.lost_memory_s]:
            del self.lost[k]

    def _led_like(self, rows: IntArray) -> npt.NDArray[np.bool_]:
        """Lights that show a pure colour in most of the frames they were seen in."""
        p = self.params
        h = self.table.share_hist[rows]
        seen = np.isfinite(h)
        with np.errstate(invalid="ignore"):
            pure = seen & ((h <= p.pure_share) | (h >= 1.0 - p.pure_share))
        return np.asarray(pure.sum(axis=1) >= p.min_pure_fraction * np.maximum(seen.sum(axis=1), 1))

    def _held(self) -> npt.NDArray[np.bool_]:
        T = self.table
        held = np.zeros(len(self.keys), dtype=bool)
        held[T.key[T.key >= 0]] = True
        return held

    def _claim(self, row: int, key: int, rate: float, offset: float, corr: float) -> None:
        T = self.table
        T.key[row] = key
        T.rate[row] = rate
        T.offset[row] = offset
        T.corr[row] = corr
        T.strikes[row] = 0
        T.doubt[row] = False
        T.hazy[row] = False
        T.unconfirmed[row] = False
        T.identified_slot[row] = self.slot
        self.lost.pop(key, None)

    def _contested(self) -> list[tuple[LostRobot, int]]:
        """Identities whose track is unconfirmed since a close encounter, as robots lost at that
        encounter (the track may have followed the other robot's light away): each with its row.
        Where the encounter was is not kept: the reach counts from where the track is now, twice
        over (both lights moved apart since)."""
        T = self.table
        out = []
        for row in np.flatnonzero(T.unconfirmed & (T.key >= 0)).tolist():
            elapsed = max(0.0, (self.t or 0.0) - float(T.met_t[row]))
            uv = (float(T.x[row, 0]), float(T.x[row, 1]))
            xy = self.plane.to_world(np.array([uv]))[0]
            rec = LostRobot(key=int(T.key[row]), rate=float(T.rate[row]), offset=float(T.offset[row]),
                            slot=int(T.met_slot[row]), t=(self.t or 0.0) - 2.0 * elapsed, uv=uv,
                            xy=(float(xy[0]), float(xy[1])))
            out.append((rec, row))
        return out

    def _reacquire(self, cand: IntArray) -> None:
        """Give lost robots their identity back: a candidate near where one was lost whose first runs
        fit its key and no other free key as well. An identity held by a track unconfirmed since a
        close encounter counts as lost there too: a candidate that shows its code takes it over."""
        p = self.params
        b = p.blink
        T = self.table
        contested = self._contested()
        records = [*self.lost.values(), *(rec for rec, _ in contested)]
        holders = [-1] * len(self.lost) + [int(T.uid[row]) for _, row in contested]
        xy = self.plane.to_world(T.seen_uv[cand])
        free = ~self._held()
        claims: dict[int, list[int]] = {}
        for i, row in enumerate(cand):
            # its latest runs only: the first ones back may be cut short by the edge of what hid it
            sides, durs = self.last_runs(int(row), limit=b.reacquire_runs)
            if len(durs) < b.reacquire_runs or len(set(sides.tolist())) < min(2, b.reacquire_runs):
                continue
            m = match_runs(sides, durs, self.key_blue, self.key_green, b)
            for j, rec in enumerate(records):
                if T.birth[row] < rec.slot - p.max_missed_identified and T.identified_slot[row] < 0:
                    continue  # a light seen all along while the robot was tracked elsewhere is not a robot
                reach = p.reacquire_radius_m + p.max_speed_mps * max(0.0, (self.t or 0.0) - rec.t)
                if math.hypot(xy[i, 0] - rec.xy[0], xy[i, 1] - rec.xy[1]) > reach:
                    continue
                allowed = np.zeros(len(self.keys), dtype=bool)
                allowed[rec.key] = True
                if best_key(m, allowed | ~free, max_cost=0, margin=1) == rec.key and m.cost[rec.key] == 0:
                    claims.setdefault(j, []).append(int(row))
        taken: set[int] = set()
        for j, rows in claims.items():
            rec = records[j]
            if len(rows) != 1 or rows[0] in taken:
                continue  # two candidates for one robot: wait until one of them is sure
            if holders[j] < 0:
                if rec.key not in self.lost:
                    continue
            else:  # take it from the unconfirmed track, if that still holds it
                held = np.flatnonzero((T.uid == holders[j]) & (T.key == rec.key) & T.unconfirmed)
                if len(held) == 0:
                    continue
                self._drop_identity(int(held[0]))
            taken.add(rows[0])
            self._claim(rows[0], rec.key, rec.rate, rec.offset, 1.0)
            self.counters["reacquisitions"] += 1

    def _identify(self, cand: IntArray) -> None:
        """Name candidates whose runs fit one free key unambiguously: the latest runs spanning
        ``min_span`` frames (``min_runs`` of them at least, both colours) at no cost; or, failing
        that, all its latest runs (up to ``max_runs``, at least ``min_runs + 1``) with one slip at
        most (a frame dropped or doubled inside the shortest span would otherwise hold the name back
        until that run is out of it), every other key at least 2 dearer either way."""
        b = self.params.blink
        T = self.table
        cand = cand[(T.key[cand] < 0) & (T.n_runs[cand] >= b.min_runs)]
        if len(cand) == 0:
            return
        cand = cand[self._led_like(cand)]
        held = self._held()
        for r in cand.tolist():
            row = int(r)
            free = ~held & ~self._seen_elsewhere(row)
            sides, durs = self.last_runs(row, span=b.min_span)
            if len(durs) < b.min_runs or float(durs.sum()) < b.min_span or len(set(sides.tolist())) < 2:
                continue
            m = match_runs(sides, durs, self.key_blue, self.key_green, b)
            k = best_key(m, free, max_cost=SLIP_COST if len(durs) >= b.min_runs + 1 else 0)
            if k is None:
                more_sides, more = self.last_runs(row, limit=b.max_runs)
                if len(more) <= len(durs) or len(more) < b.min_runs + 1:
                    continue
                sides, durs = more_sides, more
                m = match_runs(sides, durs, self.key_blue, self.key_green, b)
                k = best_key(m, free, max_cost=SLIP_COST)
                if k is None:
                    continue
            self._claim(row, k, float(m.rate[k]), float(m.offset[k]), 1.0 - float(m.cost[k]) / len(durs))
            held[k] = True
            self.counters["identifications"] += 1

    def _seen_elsewhere(self, row: int) -> npt.NDArray[np.bool_]:
        """Keys whose robot was seen surely elsewhere while this light was already seen: not this
        light's (one robot, one light). Known while the lost robot is remembered."""
        out = np.zeros(len(self.keys), dtype=bool)
        birth = int(self.table.birth[row])
        for k, rec in self.lost.items():
            if birth < rec.sure_slot - self.params.max_missed_identified:
                out[k] = True
        return out

    # --- reading the state ----------------------------------------------------------------------

    def seen_rows(self) -> IntArray:
        """Rows of the tracks that took a spot this frame."""
        return np.flatnonzero(self.table.missed == 0).astype(np.int64)

    def reported(self, rows: IntArray) -> tuple[npt.NDArray[np.bool_], FloatArray]:
        """Which rows carry their identity in this frame's report, and where (pixels (N, 2)).

        Identified, not in doubt, and confirmed since any close encounter, at the track's position;
        or, still unconfirmed, with an unconfirmed partner within ``crowd_px``: which light is whose is
        not known, so both ids are reported at the pair's midpoint (within half their distance of
        either robot).
        """
        T = self.table
        uv = T.x[rows, :2].copy()
        shown = (T.key[rows] >= 0) & ~T.doubt[rows] & ~T.hazy[rows]
        waiting = np.flatnonzero(shown & T.unconfirmed[rows])
        if len(waiting):
            pool = np.flatnonzero((T.key >= 0) & T.unconfirmed & ~T.doubt)
            for i in waiting.tolist():
                row = rows[i]
                d = np.hypot(T.x[pool, 0] - T.x[row, 0], T.x[pool, 1] - T.x[row, 1])
                d[pool == row] = np.inf
                if len(pool) and d.min() <= self.params.crowd_px:
                    uv[i] = 0.5 * (T.x[row, :2] + T.x[pool[int(d.argmin())], :2])
                else:
                    shown[i] = False
        return np.asarray(shown), uv

    def expected_labels(self, rows: IntArray) -> I8Array:
        """What each identified row's code predicts this frame: +1 blue, -1 green, 0 unsure or unidentified."""
        e = self._expected_share(rows)
        return np.where(e == 1.0, 1, np.where(e == 0.0, -1, 0)).astype(np.int8)

    def force_swap(self, uid_a: int, uid_b: int) -> None:
        """Swap the identities of two tracks (for tests of identity correction)."""
        T = self.table
        self._swap_identity(int(np.flatnonzero(T.uid == uid_a)[0]), int(np.flatnonzero(T.uid == uid_b)[0]))

    def identified_count(self) -> int:
        return int((self.table.key >= 0).sum())

    def summary(self) -> dict[str, int]:
        T = self.table
        return {**self.counters, "tracks": len(T), "identified": self.identified_count(),
                "candidates": int((T.key < 0).sum()), "lost": len(self.lost)}


def _row_percentile(values: npt.NDArray[Any], q: float, default: float, least: int = 3) -> FloatArray:
    """Per row of ``values`` (N, W), NaN where missing: its ``q`` quantile (nearest rank), or
    ``default`` where fewer than ``least`` values. One sort of the whole block (np.nanpercentile
    loops over rows in Python)."""
    v = np.sort(values, axis=1)  # NaN last
    n = np.isfinite(v).sum(axis=1)
    idx = np.clip(np.round(q * (n - 1)).astype(np.int64), 0, v.shape[1] - 1)
    picked = np.take_along_axis(v, idx[:, None], axis=1)[:, 0]
    return np.asarray(np.where(n >= least, picked, default), dtype=np.float64)


def gap_from_times(dt: float, period: float | None) -> int:
    """Camera frames between two timestamps ``dt`` seconds apart, for a frame period (s)."""
    if period is None or period <= 0 or not math.isfinite(dt):
        return 1
    return max(1, round(dt / period))
