"""The observer's core: frames in, identified and tracked robots out. Pure apart from OpenCV in spot detection.

    obs = Observer(codes=load_blink_codes("keys.yaml"), H_image_to_world=load_homography("H.yaml"))
    for frame, t in frames:                  # t: capture time in seconds
        for r in obs.process(frame, t):      # one report per tracked light seen in this frame
            if r.identified: ...             # r.id, r.u, r.v, r.x, r.y, r.theta
    obs.feed_odometry("r1", t, theta, w)     # whenever the robot's odometry arrives

Per frame: bright spots (``spots``), their colours (``colours``), tracking and blink-code
identification (``tracker``), world positions through H_image_to_world (``homography``) and
headings from the instant velocity vector fused with odometry (``heading``).

The blink code counts camera frames: each ``process`` call is one frame, and a gap in the
timestamps (a dropped frame) counts as the frames it spans, from the frame rate given in
``ObserverParams.fps`` or else estimated from the timestamps themselves.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np
import numpy.typing as npt

from observer.blink_codes import BlinkCode, check_blink_codes
from observer.colours import ColourClassifier
from observer.heading import HeadingEstimator, HeadingParams
from observer.homography import (
    adjust_world_frame,
    calibrate_homography,
    check_homography,
    pixels_per_metre,
)
from observer.image_plane import ImagePlane
from observer.spots import SpotParams, find_spots
from observer.tracker import IdentityTracker, TrackerParams, gap_from_times
from swarm.core.camera import CameraInfo
from swarm.core.errors import ConfigError

__all__ = ["Observer", "ObserverParams", "TrackReport", "adjust_world_frame", "calibrate_homography"]

U8Image = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class ObserverParams:
    """Tuning of the observer. The pixel sizes in ``tracker`` (gates, centre noise) are for a
    640-pixel-wide frame and scale with the frame's width."""

    led_radius_px: float | None = None  # apparent LED radius; None: 4 px per 640 px of frame width
    min_contrast: float = 70.0  # grey levels above the background that make a bright spot
    fps: float | None = None  # camera frame rate; None: estimated from the timestamps
    tracker: TrackerParams = field(default_factory=TrackerParams)
    heading: HeadingParams = field(default_factory=HeadingParams)

    def __post_init__(self) -> None:
        if self.fps is not None and not (math.isfinite(self.fps) and self.fps > 0):
            raise ConfigError(f"fps must be a positive number, got {self.fps}")


@dataclass(frozen=True, slots=True)
class TrackReport:
    """One tracked light seen in one frame.

    ``id`` is set only when ``identified``. u, v: LED centre (pixels, the track's filtered
    position); x, y: on the LED plane in G (m); vx, vy: world velocity (m/s); theta: heading in G
    (rad), None until known (identified robots only). ``track``: the observer's track number;
    ``colour``: what this frame's spot was classified as; ``expected``: what the robot's code
    predicts for this frame (identified only); ``corr``: the correlation that identified it;
    ``bgr``: the spot's mean colour.
    """

    id: str | None
    u: float
    v: float
    x: float
    y: float
    theta: float | None
    identified: bool
    track: int
    t: float
    vx: float
    vy: float
    colour: str
    expected: str | None
    corr: float
    bgr: tuple[float, float, float]


# a frozen dataclass's __init__ sets each field through object.__setattr__ (about 7 us for these 15, a
# frame's worth of reports with 40 robots costs a third of a millisecond); its slots' own setters, in
# field order, do the same in a quarter of the time (no defaults nor __post_init__ to run)
_REPORT_SLOTS = tuple(getattr(TrackReport, f.name).__set__ for f in fields(TrackReport))


def _report(*values: object) -> TrackReport:
    """A ``TrackReport`` of the values of its fields, in order (what ``TrackReport(*values)`` makes)."""
    r = object.__new__(TrackReport)
    for put, value in zip(_REPORT_SLOTS, values):
        put(r, value)
    return r


class Observer:
    """LED tracking and identification over a stream of frames (see the module docstring)."""

    def __init__(self, *, codes: Sequence[BlinkCode], H_image_to_world: npt.ArrayLike,
                 colours: ColourClassifier | None = None, params: ObserverParams = ObserverParams(),
                 lens: CameraInfo | None = None) -> None:
        self.codes = check_blink_codes(list(codes))
        if not self.codes:
            raise ConfigError("the observer needs at least one blink code")
        self.H = check_homography(H_image_to_world, "H_image_to_world")
        self.plane = ImagePlane(H_image_to_world=self.H, lens=lens)  # the lens: H is on undistorted pixels
        self.colours = colours or ColourClassifier()
        self.params = params
        self._tracker: IdentityTracker | None = None
        self._spot_params: SpotParams | None = None
        self._size: tuple[int, int] | None = None
        self._headings: dict[str, HeadingEstimator] = {}
        self._last_t: float | None = None
        self._dts: deque[float] = deque(maxlen=31)
        self._seconds = 0.0
        self._odometry = {"accepted": 0, "unknown_robot": 0}
        self._ids = {k.id for k in self.codes}
        self._lock = threading.Lock()  # odometry may arrive on another thread than the frames

    @property
    def tracker(self) -> IdentityTracker:
        if self._tracker is None:
            raise RuntimeError("no frame processed yet")
        return self._tracker

    def _setup(self, width: int, height: int) -> None:
        p = self.params
        radius = p.led_radius_px if p.led_radius_px is not None else 4.0 * width / 640.0
        self._spot_params = SpotParams(led_radius_px=radius, min_contrast=p.min_contrast)
        scale = pixels_per_metre(self.H, (width / 2.0, height / 2.0))
        tp = p.tracker
        if width != 640:  # pixel sizes in TrackerParams are for 640-px-wide frames
            f = width / 640.0
            tp = replace(tp, gate_px=tp.gate_px * f, max_gate_px=tp.max_gate_px * f,
                         meas_sigma_px=tp.meas_sigma_px * f)
        self._tracker = IdentityTracker(codes=self.codes, H_image_to_world=self.H, px_per_m=scale, params=tp,
                                        lens=self.plane.lens)
        self._size = (width, height)

    def set_homography(self, H_image_to_world: npt.ArrayLike) -> None:
        """Use a new H_image_to_world from the next frame on (a recalibration, e.g. from the page).

        Tracks live in pixels, so they and their identities carry over; world positions, the
        image scale and the headings (which live in the world frame, now another one) are redone.
        Safe to call from another thread than ``process``.
        """
        H = check_homography(H_image_to_world, "H_image_to_world")
        with self._lock:
            self.H = H
            self.plane = self.plane.with_homography(H)
            self._headings.clear()
            if self._tracker is not None and self._size is not None:
                width, height = self._size
                self._tracker.set_homography(H, pixels_per_metre(H, (width / 2.0, height / 2.0)))

    def _gap(self, t: float) -> int:
        if self._last_t is None:
            self._last_t = t
            return 1
        dt = t - self._last_t
        self._last_t = t
        if not dt > 0:
            return 1
        if self.params.fps is not None:
            return gap_from_times(dt, 1.0 / self.params.fps)
        period = float(np.median(self._dts)) if len(self._dts) >= 3 else None
        self._dts.append(dt)
        return gap_from_times(dt, period)

    def process(self, frame_bgr: U8Image, t: float) -> list[TrackReport]:
        """Track and identify the lights of one frame (H, W, 3) uint8 BGR captured at ``t`` (s)."""
        start = time.perf_counter()
        if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3:
            raise ValueError(f"frame must be (H, W, 3) BGR, got shape {frame_bgr.shape}")
        height, width = frame_bgr.shape[:2]
        if self._size is None:
            self._setup(width, height)
        elif self._size != (width, height):
            raise ValueError(f"frame size changed from {self._size[0]}x{self._size[1]} to {width}x{height}")
        assert self._spot_params is not None and self._tracker is not None
        spots = find_spots(frame_bgr, self._spot_params)
        logits = self.colours.score(spots.bgr)
        tracker = self._tracker
        with self._lock:
            tracker.step(t, self._gap(t), spots.uv, logits, spots.bgr)
            reports = self._reports(tracker, t)
        self._seconds += time.perf_counter() - start
        return reports

    def _reports(self, tracker: IdentityTracker, t: float) -> list[TrackReport]:
        T = tracker.table
        rows = tracker.seen_rows()
        if len(rows) == 0:
            return []
        shown, uv = tracker.reported(rows)
        xy, vel = self.plane.to_world_with_velocity(uv, T.x[rows, 2:4])
        expected = tracker.expected_labels(rows)
        codes = np.where(shown, T.code[rows], -1).tolist()
        out: list[TrackReport] = []
        for i, (k, (u, v), (x, y), (vx, vy), uid, lab, exp, corr, bgr) in enumerate(zip(
                codes, uv.tolist(), xy.tolist(), vel.tolist(), T.uid[rows].tolist(), T.share[rows].tolist(),
                expected.tolist(), T.corr[rows].tolist(), T.bgr[rows].tolist())):
            del i
            robot_id = self.codes[k].id if k >= 0 else None
            theta = None
            if robot_id is not None:
                est = self._headings.get(robot_id)
                if est is None:
                    est = self._headings[robot_id] = HeadingEstimator(self.params.heading)
                theta = est.update(t, vx, vy)
            out.append(_report(  # TrackReport's fields in order
                robot_id, u, v, x, y, theta, robot_id is not None, uid, t, vx, vy, "blue" if lab >= 0.5 else "green",
                None if exp == 0 else ("blue" if exp > 0 else "green"), corr, (bgr[0], bgr[1], bgr[2])))
        return out

    def feed_odometry(self, robot_id: str, t: float, theta: float, w: float, v: float | None = None) -> None:
        """The robot's odometry at ``t`` (s): heading ``theta`` in its own odometry frame (rad),
        turn rate ``w`` (rad/s) and, optionally, forward speed ``v`` (m/s, negative reversing).
        Safe to call from another thread than ``process``. Unknown robot ids are counted and ignored."""
        with self._lock:
            if robot_id not in self._ids:
                self._odometry["unknown_robot"] += 1
                return
            est = self._headings.get(robot_id)
            if est is None:
                est = self._headings[robot_id] = HeadingEstimator(self.params.heading)
            est.feed_odometry(t, theta, w, v)
            self._odometry["accepted"] += 1

    def heading(self, robot_id: str) -> float | None:
        """The latest heading estimate of a robot in G (rad), None if unknown."""
        est = self._headings.get(robot_id)
        return None if est is None else est.theta

    def stats(self) -> dict[str, int | float]:
        """Counters: frames, spots, tracks, identifications, re-identifications, releases, ... and timing."""
        out: dict[str, int | float] = dict(self._tracker.summary()) if self._tracker is not None else {"frames": 0}
        out["odometry_accepted"] = self._odometry["accepted"]
        out["odometry_unknown_robot"] = self._odometry["unknown_robot"]
        frames = int(out.get("frames", 0))
        out["ms_per_frame"] = 1e3 * self._seconds / frames if frames else 0.0
        return out
