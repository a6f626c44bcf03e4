"""Tracks of bright spots, identified by their LEDs' blink codes: one online loop over the parts.

Pure: spots (centres, colour logits) and a time in, track state out; no image, no I/O. Every
frame (``IdentityTracker.step``):

1. **Association** (``observer.association``): Kalman prediction, gated colour-aware optimal
   assignment of spots to tracks, and the tracks that came too close to tell (ambiguous,
   merged). A track without a spot coasts for ``max_missed_*`` frames; a spot without a track
   starts a new candidate.
2. **Runs** (``observer.runs``, ``observer.blink``): each spot's colour becomes a blue share in
   [0, 1] between its light's own levels; each track measures its light's switches to a fraction
   of a frame and the runs between them.
3. **Verification** (``observer.verification``): every identity checked against its code, every
   run and every frame; released when the runs or colours say it is not that robot.
4. **Naming** (``observer.naming``): candidates identified by the one code their runs fit, lost
   robots given their identity back near where they were lost.

The state is one struct of arrays (``observer.track_state.TrackTable``), one row per track.
No identity ever goes to a light whose runs fit no code: a steady lamp has no switches, a
reflection no pure colours, a light blinking a foreign rhythm conflicts or slips at every run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from observer import kalman
from observer.association import ambiguous as ambiguous_tracks
from observer.association import associate, crowded_spots, near_other_track
from observer.association import merged as merged_tracks
from observer.blink import ShareScale
from observer.blink_codes import BlinkCode
from observer.image_plane import ImagePlane
from observer.naming import identify, reacquire
from observer.runs import colour_levels, expected_share, extend_runs, last_runs
from observer.track_state import IDENTITY, RING, FloatArray, I8Array, IntArray, LostRobot, TrackTable
from observer.tracker_params import TrackerParams
from observer.verification import check_blind_and_impure, check_colours, verify
from swarm.core.camera import CameraInfo
from swarm.core.errors import ConfigError

__all__ = ["IdentityTracker", "LostRobot", "TrackerParams", "gap_from_times"]

LEVEL_EVERY = 4  # frames between refreshes of the lights' colour levels


class IdentityTracker:
    """Multi-target tracking and blink-code identification of LED spots (see the module docstring)."""

    def __init__(self, *, codes: Sequence[BlinkCode], H_image_to_world: npt.ArrayLike, px_per_m: float,
                 params: TrackerParams = TrackerParams(), scale: ShareScale | None = None,
                 lens: CameraInfo | None = None) -> None:
        if not codes:
            raise ConfigError("the tracker needs at least one blink code")
        if not px_per_m > 0:
            raise ConfigError(f"px_per_m must be positive, got {px_per_m}")
        self.codes = list(codes)
        self.params = params
        self.scale = scale or ShareScale()
        self.plane = ImagePlane(H_image_to_world=np.asarray(H_image_to_world, dtype=np.float64), lens=lens)
        self.px_per_m = px_per_m
        self.code_blue = np.array([k.blue for k in codes], dtype=np.int64)
        self.code_green = np.array([k.green for k in codes], dtype=np.int64)
        self.code_period = self.code_blue + self.code_green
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
        expected = self.expected_share(np.arange(len(T)))  # what each code is sure of this frame (before its runs)
        rows, cols = associate(T, z, beta, expected, p, self.r)
        crowded = crowded_spots(z, p.colour_crowd_px)
        near = near_other_track(T, p.crowd_px)
        ambiguous = ambiguous_tracks(T, rows, cols, z, near, p)
        merged, shared = merged_tracks(T, rows, cols, z, near, p.crowd_px)
        # a light two robots share (their spots merged as they pass) is at neither: both go on by their
        # own motion until the lights part, so each takes its own light again
        one_of_two = np.isin(cols, shared) if len(shared) else np.zeros(len(cols), dtype=bool)  # (isin: ~30 us)
        kalman.update(T.x, T.P, rows[~one_of_two], z[cols[~one_of_two]], self.r)
        T.missed[:] += 1
        T.missed[rows] = 0
        T.missed[merged] = 0  # seen, in the light it shares
        T.risk[merged] = p.risk_runs
        T.hits[rows] += 1
        # a robot passing close by may have taken this track's light: its id waits for colours that say whose
        newly = ambiguous & (T.code >= 0) & ~T.unconfirmed
        T.unconfirmed[ambiguous & (T.code >= 0)] = True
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
            colour_levels(T, self.scale)
        T.share[rows] = np.clip((logit[cols] - T.level_green[rows]) / (T.level_blue[rows] - T.level_green[rows]), 0, 1)
        rows_c = rows[clear]
        T.bgr[rows] = col_bgr[cols]
        T.seen_uv[rows] = z[cols]
        T.share_hist[:, col] = T.share
        T.share_hist[rows[~clear], col] = np.nan
        self._learn_scale(rows_c, expected[rows_c])
        check_colours(self, rows_c, near, expected[rows_c])
        closed = extend_runs(T, rows_c, T.share[rows_c], gap - 1, self.slot, p.pure_share)
        self.counters["runs"] += len(closed)
        verify(self, closed)
        check_blind_and_impure(self)
        T.sure_slot[(T.missed == 0) & (T.code >= 0) & ~T.unconfirmed & ~T.doubt & ~T.hazy] = self.slot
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
        cand = np.flatnonzero((T.code < 0) & (T.missed == 0) & just)
        if len(cand) and (self.lost or (T.unconfirmed & (T.code >= 0)).any()):
            reacquire(self, cand)
        identify(self, cand)


    # --- what the code says -----------------------------------------------------------------

    def last_runs(self, row: int, *, span: float | None = None, limit: int = RING) -> tuple[I8Array, FloatArray]:
        """The track's latest consecutive complete runs (``runs.last_runs``)."""
        return last_runs(self.table, row, self.params.blink.min_runs, span=span, limit=limit)

    def expected_share(self, rows: IntArray) -> FloatArray:
        """Blue share each identified row's code predicts now when sure (1 or 0), NaN elsewhere."""
        return expected_share(self.table, rows, self.code_blue, self.code_period, self.slot)

    def _learn_scale(self, rows: IntArray, expected: FloatArray) -> None:
        """The share scale's levels from identified lights mid-run (their colour is sure: ``expected``)."""
        T = self.table
        if len(rows) == 0:
            return
        blue = rows[expected == 1.0]
        green = rows[expected == 0.0]
        if len(blue) or len(green):
            self.scale.learn(T.logit[blue], T.logit[green])


    # --- identities (their checks: observer.verification; naming: observer.naming) ----------

    def release(self, row: int) -> None:
        """The track loses its identity; its robot is remembered as lost where the track last saw it."""
        self._remember(row)
        self.drop_identity(row)


    def drop_identity(self, row: int) -> None:
        T = self.table
        T.code[row] = -1
        T.fresh_run[row] = T.n_runs[row]  # the runs that failed it may not name it again
        T.strikes[row] = 0
        T.doubt[row] = False
        self.counters["releases"] += 1


    def _remember(self, row: int) -> None:
        T = self.table
        uv = (float(T.seen_uv[row, 0]), float(T.seen_uv[row, 1]))
        xy = self.plane.to_world(np.array([uv]))[0]
        k = int(T.code[row])
        self.lost[k] = LostRobot(code=k, rate=float(T.rate[row]), offset=float(T.offset[row]), slot=self.slot,
                                 t=self.t or 0.0, uv=uv, xy=(float(xy[0]), float(xy[1])),
                                 sure_slot=int(T.sure_slot[row]))


    def claim(self, row: int, code: int, rate: float, offset: float, corr: float) -> None:
        T = self.table
        T.code[row] = code
        T.rate[row] = rate
        T.offset[row] = offset
        T.corr[row] = corr
        T.strikes[row] = 0
        T.doubt[row] = False
        T.hazy[row] = False
        T.unconfirmed[row] = False
        T.identified_slot[row] = self.slot
        self.lost.pop(code, None)


    def swap_identity(self, a: int, b: int, extra: tuple[str, ...] = ()) -> None:
        """Swap two rows' identities (and the ``extra`` fields)."""
        self.table.swap(a, b, IDENTITY + extra)


    def held_codes(self) -> npt.NDArray[np.bool_]:
        T = self.table
        held = np.zeros(len(self.codes), dtype=bool)
        held[T.code[T.code >= 0]] = True
        return held


    # --- tracks -------------------------------------------------------------------------------

    def _drop(self) -> npt.NDArray[np.bool_] | None:
        """Drop candidates and identified tracks missed too long; the mask of the rows kept, None if all."""
        p = self.params
        T = self.table
        cand_gone = (T.code < 0) & (T.missed > p.max_missed_candidate)
        ident_gone = (T.code >= 0) & (T.missed > p.max_missed_identified)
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
                 hits=np.ones(m, dtype=np.int64), code=np.full(m, -1, dtype=np.int64), rate=np.ones(m),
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
        shown = (T.code[rows] >= 0) & ~T.doubt[rows] & ~T.hazy[rows]
        waiting = np.flatnonzero(shown & T.unconfirmed[rows])
        if len(waiting):
            pool = np.flatnonzero((T.code >= 0) & T.unconfirmed & ~T.doubt)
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
        e = self.expected_share(rows)
        return np.where(e == 1.0, 1, np.where(e == 0.0, -1, 0)).astype(np.int8)

    def force_swap(self, uid_a: int, uid_b: int) -> None:
        """Swap the identities of two tracks (for tests of identity correction)."""
        T = self.table
        self.swap_identity(int(np.flatnonzero(T.uid == uid_a)[0]), int(np.flatnonzero(T.uid == uid_b)[0]))

    def identified_count(self) -> int:
        return int((self.table.code >= 0).sum())

    def summary(self) -> dict[str, int]:
        T = self.table
        return {**self.counters, "tracks": len(T), "identified": self.identified_count(),
                "candidates": int((T.code < 0).sum()), "lost": len(self.lost)}



def gap_from_times(dt: float, period: float | None) -> int:
    """Camera frames between two timestamps ``dt`` seconds apart, for a frame period (s)."""
    if period is None or period <= 0 or not math.isfinite(dt):
        return 1
    return max(1, round(dt / period))
