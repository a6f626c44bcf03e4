"""Tracks of bright spots, identified by their blink codes: the paper's III-A and III-B in one online loop.

Pure: spots (centres and colour labels) and a time in, track state out; no image, no I/O.
Every frame:

1. **Association.** Every track (candidate or identified) predicts its position with its Kalman
   filter (``kalman``, time in seconds); each spot extends at most one track and each track
   takes at most one spot (the proximity constraint), by optimal assignment of distances within
   each track's gate (a few sigmas of its predicted position, within [gate_px, max_gate_px]).
   A track without a spot is kept alive (coasting) for ``max_missed_*`` frames; a spot without a
   track starts a new candidate.
2. **Blink codes.** Each track keeps the colour labels of its last ``window`` frames (+1 blue,
   -1 green, 0 not seen): its blink code.
3. **Identification** (paper III-A). Candidates whose code has ``min_code_frames`` observed
   frames and whose track quality index (observed frames / frames lived, within the window) is
   at least ``tqi_thr`` are correlated against every key not held by a live identified track
   (circular cross-correlation, ``codes``); the unique mapping above ``key_corr_thr`` names them.
   The best phase comes with the match, so from then on the track knows what colour its LED
   must show in every frame.
4. **Continuous re-verification.** An identified track compares each observed colour with the
   one its key and phase predict; ``verify_max_disagree`` disagreements within the last
   ``verify_window`` frames release the identity (a swap, or a wrong identity, is undone), and
   the robot is remembered as lost.
5. **Re-identification.** A lost robot (occluded past ``max_missed_identified`` frames, or
   released) is remembered with its key phase for ``lost_memory_s``. A new candidate whose first
   ``reacquire_frames`` observed colours all match that phase, within reach of where the robot
   was lost (``reacquire_radius_m`` plus ``max_speed_mps`` times the time lost), and that matches
   no other lost robot, takes the identity back at once; otherwise the candidate is identified
   by correlation as any other.

No identity ever goes to a code that correlates below ``key_corr_thr`` with every key: a steady
lamp (a constant code correlates 0), a reflection, or a light blinking an unknown pattern.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment  # type: ignore[import-untyped]

from observer import kalman
from observer.codes import KeyTemplates, correlate, unique_mapping
from observer.homography import apply_homography
from observer.keys import Key
from swarm.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
I8Array = npt.NDArray[np.int8]
_FAR = 1e9


@dataclass(frozen=True)
class TrackerParams:
    """Tuning of the identifying tracker. Frame counts are camera frames; times are seconds."""

    window: int = 48  # frames of blink code kept per track
    min_code_frames: int = 32  # observed frames before a code is matched (the paper's m)
    tqi_thr: float = 0.8  # TQIThr
    key_corr_thr: float = 0.9  # KeyCorrThr
    gate_px: float = 6.0  # smallest association gate (pixels)
    max_gate_px: float = 16.0  # largest association gate (pixels)
    gate_sigmas: float = 4.0  # gate in predicted-position sigmas, between the two
    max_missed_candidate: int = 10  # frames a candidate is kept alive without a spot
    max_missed_identified: int = 8  # frames an identified track coasts before its robot is lost
    verify_window: int = 16  # frames over which an identity is re-verified
    verify_max_disagree: int = 4  # disagreements in that window that release the identity
    reacquire_frames: int = 4  # matching observed colours that re-identify a lost robot
    reacquire_radius_m: float = 0.15  # reach around where a robot was lost, plus max speed x time
    lost_memory_s: float = 30.0  # how long a lost robot's phase is remembered
    max_speed_mps: float = 0.6  # robots' top speed, for the reach of re-identification
    accel_sigma_mps2: float = 1.0  # Kalman process noise (white acceleration)
    meas_sigma_px: float = 0.5  # spot centre noise
    init_speed_mps: float = 0.3  # velocity uncertainty of a new track
    max_tracks: int = 512  # no new candidates beyond this many tracks

    def __post_init__(self) -> None:
        if not 1 <= self.min_code_frames <= self.window:
            raise ConfigError(f"min_code_frames must be in 1..window ({self.window}), got {self.min_code_frames}")
        if not 0.0 <= self.tqi_thr <= 1.0:
            raise ConfigError(f"tqi_thr must be in [0, 1], got {self.tqi_thr}")
        if not -1.0 < self.key_corr_thr <= 1.0:
            raise ConfigError(f"key_corr_thr must be in (-1, 1], got {self.key_corr_thr}")
        if not 0 < self.gate_px <= self.max_gate_px:
            raise ConfigError(f"need 0 < gate_px <= max_gate_px, got {self.gate_px}, {self.max_gate_px}")
        if not 1 <= self.verify_max_disagree <= self.verify_window:
            raise ConfigError("verify_max_disagree must be in 1..verify_window")
        if self.reacquire_frames < 1:
            raise ConfigError(f"reacquire_frames must be >= 1, got {self.reacquire_frames}")


@dataclass
class LostRobot:
    """An identified robot that is not tracked now: its key and the phase it had at ``slot``."""

    key: int
    psi: int
    slot: int
    t: float
    uv: tuple[float, float]
    xy: tuple[float, float]


# per-track arrays: name -> (trailing shape factory, dtype); rows are tracks
def _fields(window: int, verify: int) -> dict[str, tuple[tuple[int, ...], Any]]:
    return {
        "uid": ((), np.int64), "x": ((4,), np.float64), "P": ((3,), np.float64),
        "hist": ((window,), np.int8), "agree": ((verify,), np.int8),
        "birth": ((), np.int64), "fresh": ((), np.int64), "missed": ((), np.int64), "hits": ((), np.int64),
        "key": ((), np.int64), "psi": ((), np.int64), "label": ((), np.int8), "bgr": ((3,), np.float64),
        "corr": ((), np.float64), "seen_uv": ((2,), np.float64), "identified_slot": ((), np.int64),
    }


@dataclass
class TrackTable:
    """Struct of arrays, one row per live track (rows are renumbered when tracks are dropped)."""

    window: int
    verify: int
    arrays: dict[str, npt.NDArray[Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, (shape, dtype) in _fields(self.window, self.verify).items():
            self.arrays[name] = np.zeros((0, *shape), dtype=dtype)

    def __len__(self) -> int:
        return len(self.arrays["uid"])

    def __getattr__(self, name: str) -> npt.NDArray[Any]:
        arrays = self.__dict__.get("arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def keep(self, mask: npt.NDArray[np.bool_]) -> None:
        for name in self.arrays:
            self.arrays[name] = self.arrays[name][mask]

    def append(self, **columns: npt.NDArray[Any]) -> None:
        n = len(next(iter(columns.values())))
        for name, arr in self.arrays.items():
            new = columns.get(name)
            if new is None:
                new = np.zeros((n, *arr.shape[1:]), dtype=arr.dtype)
            self.arrays[name] = np.concatenate([arr, np.asarray(new, dtype=arr.dtype).reshape(n, *arr.shape[1:])])


class IdentityTracker:
    """Multi-target tracking and blink-code identification of LED spots (see the module docstring)."""

    def __init__(self, *, keys: Sequence[Key], H_image_to_world: npt.ArrayLike, px_per_m: float,
                 params: TrackerParams = TrackerParams()) -> None:
        if not keys:
            raise ConfigError("the tracker needs at least one key")
        if not px_per_m > 0:
            raise ConfigError(f"px_per_m must be positive, got {px_per_m}")
        self.keys = list(keys)
        self.params = params
        self.H = np.asarray(H_image_to_world, dtype=np.float64)
        self.px_per_m = px_per_m
        self.templates = KeyTemplates.build([k.pair for k in keys], params.window)
        self.key_blue = np.array([k.blue for k in keys], dtype=np.int64)
        self.key_period = np.array([k.period for k in keys], dtype=np.int64)
        self.table = TrackTable(params.window, params.verify_window)
        self.lost: dict[int, LostRobot] = {}
        self.slot = -1
        self.t: float | None = None
        self._next_uid = 1
        self.q = (params.accel_sigma_mps2 * px_per_m) ** 2
        self.r = params.meas_sigma_px**2
        self.counters: dict[str, int] = {
            "frames": 0, "spots": 0, "tracks_started": 0, "identifications": 0, "reacquisitions": 0,
            "releases": 0, "robots_lost": 0, "candidates_dropped": 0,
        }

    def set_homography(self, H_image_to_world: npt.ArrayLike, px_per_m: float) -> None:
        """A new H_image_to_world and image scale (recalibration); tracks, in pixels, carry over."""
        if not px_per_m > 0:
            raise ConfigError(f"px_per_m must be positive, got {px_per_m}")
        self.H = np.asarray(H_image_to_world, dtype=np.float64)
        self.px_per_m = px_per_m
        self.q = (self.params.accel_sigma_mps2 * px_per_m) ** 2

    # --- the step -------------------------------------------------------------------------------

    def step(self, t: float, gap: int, uv: npt.ArrayLike, labels: npt.ArrayLike, bgr: npt.ArrayLike) -> None:
        """One frame at time ``t`` (s), ``gap`` camera frames after the previous one: spot centres
        ``uv`` (M, 2), colour labels (M,) (+1 blue, -1 green), mean colours ``bgr`` (M, 3)."""
        p = self.params
        T = self.table
        z = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        lab = np.asarray(labels, dtype=np.int8).reshape(-1)
        col_bgr = np.asarray(bgr, dtype=np.float64).reshape(-1, 3)
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        self.t = t
        self._advance(1 if self.slot < 0 else max(1, int(gap)))
        self.counters["frames"] += 1
        self.counters["spots"] += len(z)
        kalman.predict(T.x, T.P, dt, self.q)
        rows, cols = self._associate(z)
        kalman.update(T.x, T.P, rows, z[cols], self.r)
        T.missed[:] += 1
        T.missed[rows] = 0
        T.hits[rows] += 1
        T.label[:] = 0
        T.label[rows] = lab[cols]
        T.bgr[rows] = col_bgr[cols]
        T.seen_uv[rows] = z[cols]
        T.hist[:, self.slot % p.window] = T.label
        self._verify()
        self._drop()
        new = np.ones(len(z), dtype=bool)
        new[cols] = False
        self._start(z[new], lab[new], col_bgr[new])
        self._expire_lost()
        if self.lost:
            self._reacquire()
        self._identify()

    def _advance(self, gap: int) -> None:
        p = self.params
        T = self.table
        for s in range(self.slot + 1, self.slot + 1 + min(gap, max(p.window, p.verify_window))):
            T.hist[:, s % p.window] = 0
            T.agree[:, s % p.verify_window] = 0
        self.slot += gap
        ident = T.key >= 0
        if ident.any():
            T.psi[ident] = (T.psi[ident] + gap) % self.key_period[T.key[ident]]

    def _associate(self, z: FloatArray) -> tuple[IntArray, IntArray]:
        p = self.params
        T = self.table
        empty = np.zeros(0, dtype=np.int64)
        if len(T) == 0 or len(z) == 0:
            return empty, empty
        d = np.hypot(T.x[:, None, 0] - z[None, :, 0], T.x[:, None, 1] - z[None, :, 1])
        gate = np.minimum(np.maximum(p.gate_sigmas * kalman.innovation_sigma(T.P, self.r), p.gate_px),
                          p.max_gate_px)
        allowed = d <= gate[:, None]
        any_row = allowed.any(axis=1)
        if not any_row.any():
            return empty, empty
        ri = np.flatnonzero(any_row)
        ci = np.flatnonzero(allowed.any(axis=0))
        sub_allowed = allowed[np.ix_(ri, ci)]
        cost = np.where(sub_allowed, d[np.ix_(ri, ci)], _FAR)
        r_idx, c_idx = linear_sum_assignment(cost)
        ok = sub_allowed[r_idx, c_idx]
        return ri[r_idx[ok]].astype(np.int64), ci[c_idx[ok]].astype(np.int64)

    def _expected(self, rows: IntArray) -> I8Array:
        T = self.table
        return np.where(T.psi[rows] < self.key_blue[T.key[rows]], 1, -1).astype(np.int8)

    def _verify(self) -> None:
        p = self.params
        T = self.table
        ident = np.flatnonzero(T.key >= 0)
        if len(ident) == 0:
            return
        seen = ident[T.label[ident] != 0]
        col = self.slot % p.verify_window
        T.agree[seen, col] = np.where(T.label[seen] == self._expected(seen), 1, -1)
        bad = ident[(T.agree[ident] < 0).sum(axis=1) >= p.verify_max_disagree]
        for row in bad:
            self._remember(int(row))
            T.key[row] = -1
            T.agree[row] = 0
            T.fresh[row] = self.slot + 1  # only what it sees from now on may re-identify it
            self.counters["releases"] += 1

    def _remember(self, row: int) -> None:
        T = self.table
        uv = (float(T.seen_uv[row, 0]), float(T.seen_uv[row, 1]))
        xy = apply_homography(self.H, np.array([uv]))[0]
        k = int(T.key[row])
        self.lost[k] = LostRobot(key=k, psi=int(T.psi[row]), slot=self.slot, t=self.t or 0.0, uv=uv,
                                 xy=(float(xy[0]), float(xy[1])))

    def _drop(self) -> None:
        p = self.params
        T = self.table
        cand_gone = (T.key < 0) & (T.missed > p.max_missed_candidate)
        ident_gone = (T.key >= 0) & (T.missed > p.max_missed_identified)
        for row in np.flatnonzero(ident_gone):
            self._remember(int(row))
            self.counters["robots_lost"] += 1
        self.counters["candidates_dropped"] += int(cand_gone.sum())
        gone = cand_gone | ident_gone
        if gone.any():
            T.keep(~gone)

    def _start(self, z: FloatArray, lab: I8Array, bgr: FloatArray) -> None:
        p = self.params
        T = self.table
        room = p.max_tracks - len(T)
        if len(z) == 0 or room <= 0:
            return
        z, lab, bgr = z[:room], lab[:room], bgr[:room]
        m = len(z)
        x, P = kalman.initial_state(z, self.r, p.init_speed_mps * self.px_per_m)
        hist = np.zeros((m, p.window), dtype=np.int8)
        hist[:, self.slot % p.window] = lab
        slot = np.full(m, self.slot, dtype=np.int64)
        T.append(uid=np.arange(self._next_uid, self._next_uid + m), x=x, P=P, hist=hist, birth=slot, fresh=slot,
                 hits=np.ones(m, dtype=np.int64), key=np.full(m, -1, dtype=np.int64), label=lab, bgr=bgr,
                 seen_uv=z, identified_slot=np.full(m, -1, dtype=np.int64))
        self._next_uid += m
        self.counters["tracks_started"] += m

    def _expire_lost(self) -> None:
        if self.t is None:
            return
        for k in [k for k, rec in self.lost.items() if self.t - rec.t > self.params.lost_memory_s]:
            del self.lost[k]

    def _codes(self, rows: IntArray) -> tuple[I8Array, IntArray]:
        """Blink codes of ``rows``, oldest first (len(rows), window), and the slot of each column."""
        w = self.params.window
        slots = self.slot - w + 1 + np.arange(w)
        return self.table.hist[rows][:, slots % w], slots

    def _claim(self, row: int, key: int, psi: int, corr: float) -> None:
        T = self.table
        T.key[row] = key
        T.psi[row] = psi
        T.corr[row] = corr
        T.agree[row] = 0
        T.identified_slot[row] = self.slot
        self.lost.pop(key, None)

    def _reacquire(self) -> None:
        p = self.params
        T = self.table
        cand = np.flatnonzero((T.key < 0) & (T.missed == 0))
        if len(cand) == 0:
            return
        codes, slots = self._codes(cand)
        seen = (codes != 0) & (slots[None, :] >= T.fresh[cand][:, None])
        n_seen = seen.sum(axis=1)
        ok = (n_seen >= p.reacquire_frames) & (n_seen <= 3 * p.reacquire_frames)
        if not ok.any():
            return
        cand, codes, seen = cand[ok], codes[ok], seen[ok]
        xy = apply_homography(self.H, T.seen_uv[cand])
        records = list(self.lost.values())
        match = np.zeros((len(cand), len(records)), dtype=bool)
        for j, rec in enumerate(records):
            period = int(self.key_period[rec.key])
            expected = np.where((rec.psi + slots - rec.slot) % period < self.key_blue[rec.key], 1, -1)
            agrees = ~((codes != expected[None, :]) & seen).any(axis=1)
            reach = p.reacquire_radius_m + p.max_speed_mps * max(0.0, (self.t or 0.0) - rec.t)
            near = np.hypot(xy[:, 0] - rec.xy[0], xy[:, 1] - rec.xy[1]) <= reach
            match[:, j] = agrees & near
        for i, j in zip(*np.nonzero(match)):
            if match[i].sum() == 1 and match[:, j].sum() == 1:
                rec = records[j]
                psi = (rec.psi + self.slot - rec.slot) % int(self.key_period[rec.key])
                self._claim(int(cand[i]), rec.key, int(psi), 1.0)
                self.counters["reacquisitions"] += 1

    def _identify(self) -> None:
        p = self.params
        T = self.table
        cand = np.flatnonzero((T.key < 0) & (T.missed == 0))
        if len(cand) == 0:
            return
        codes, _ = self._codes(cand)
        n_obs = (codes != 0).sum(axis=1)
        lived = np.minimum(self.slot - T.birth[cand] + 1, p.window)
        eligible = (n_obs >= p.min_code_frames) & (n_obs >= p.tqi_thr * lived)
        if not eligible.any():
            return
        held = np.zeros(len(self.keys), dtype=bool)
        held[T.key[T.key >= 0]] = True
        free = np.flatnonzero(~held)
        if len(free) == 0:
            return
        rows = cand[eligible]
        ccm, phase = correlate(codes[eligible], self.templates)
        for i, j in unique_mapping(ccm[:, free], p.key_corr_thr):
            k = int(free[j])
            self._claim(int(rows[i]), k, int(phase[i, k]), float(ccm[i, k]))
            self.counters["identifications"] += 1

    # --- reading the state ----------------------------------------------------------------------

    def seen_rows(self) -> IntArray:
        """Rows of the tracks that took a spot this frame."""
        return np.flatnonzero(self.table.missed == 0).astype(np.int64)

    def expected_labels(self, rows: IntArray) -> I8Array:
        """What each identified row's key predicts this frame (+1 / -1), 0 for unidentified rows."""
        T = self.table
        out = np.zeros(len(rows), dtype=np.int8)
        ident = T.key[rows] >= 0
        if ident.any():
            out[ident] = self._expected(rows[ident])
        return out

    def tqi(self, rows: IntArray) -> FloatArray:
        T = self.table
        codes, _ = self._codes(rows)
        lived = np.minimum(self.slot - T.birth[rows] + 1, self.params.window)
        return np.asarray((codes != 0).sum(axis=1) / np.maximum(lived, 1))

    def force_swap(self, uid_a: int, uid_b: int) -> None:
        """Swap the identities of two tracks (for tests of identity correction)."""
        T = self.table
        ia = int(np.flatnonzero(T.uid == uid_a)[0])
        ib = int(np.flatnonzero(T.uid == uid_b)[0])
        for name in ("key", "psi"):
            arr = T.arrays[name]
            arr[ia], arr[ib] = arr[ib], arr[ia]
        T.agree[[ia, ib]] = 0

    def identified_count(self) -> int:
        return int((self.table.key >= 0).sum())

    def summary(self) -> dict[str, int]:
        T = self.table
        return {**self.counters, "tracks": len(T), "identified": self.identified_count(),
                "candidates": int((T.key < 0).sum()), "lost": len(self.lost)}


def gap_from_times(dt: float, period: float | None) -> int:
    """Camera frames between two timestamps ``dt`` seconds apart, for a frame period (s)."""
    if period is None or period <= 0 or not math.isfinite(dt):
        return 1
    return max(1, round(dt / period))
