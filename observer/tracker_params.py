"""Tuning of the identifying tracker (``observer.tracker``): gates, colours, encounters, time-outs."""

from __future__ import annotations

from dataclasses import dataclass, field

from observer.blink import BlinkParams
from swarm.core.errors import ConfigError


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
    impure_frames: int = 6  # an identified light impure in more of its last this many frames than its code explains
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
