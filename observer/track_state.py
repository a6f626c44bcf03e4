"""What the tracker knows of each track: one struct of arrays, one row per track (pure bookkeeping).

``TrackTable`` holds every per-track quantity as an array whose first axis is the track (Kalman
state, colour history and levels, the run in progress and the completed runs, the identity and
its doubts); rows are renumbered when tracks are dropped. ``LostRobot`` is what is remembered of a
robot no track holds any more.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
I8Array = npt.NDArray[np.int8]
RING = 32  # completed runs kept per track
# what a track knows of its light's code: the run in progress and the runs before. Through a close
# encounter (the light's colour unused) it is the code of the light the track had before: a swap of
# lights found afterwards swaps it with the identity
CODE_STATE = ("side", "run_start", "run_clean", "prev_share", "prev_slot", "unseen", "steady", "r_side", "r_dur",
              "n_runs", "fresh_run")
IDENTITY = ("code", "rate", "offset", "corr", "identified_slot")  # what a swap of identities swaps


@dataclass
class LostRobot:
    """An identified robot that is not tracked now: its blink code (an index), rate, where and when it was last seen."""

    code: int
    rate: float
    offset: float
    slot: int
    t: float
    uv: tuple[float, float]
    xy: tuple[float, float]
    sure_slot: int = -1  # the last frame its light was seen with its identity sure (confirmed, no doubt)


def track_fields(window: int) -> dict[str, tuple[tuple[int, ...], Any]]:
    """Per-track arrays: name -> (trailing shape, dtype)."""
    return {
        "uid": ((), np.int64), "x": ((4,), np.float64), "P": ((3,), np.float64),
        "share_hist": ((window,), np.float32),  # blue share per frame, NaN unseen
        "logit_hist": ((window,), np.float32),  # colour logit per frame, NaN unseen or not its own colour
        "level_blue": ((), np.float64), "level_green": ((), np.float64),  # its pure colours' logits
        "birth": ((), np.int64), "missed": ((), np.int64), "hits": ((), np.int64),
        "code": ((), np.int64), "rate": ((), np.float64), "offset": ((), np.float64), "strikes": ((), np.int64),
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
        for name, (shape, dtype) in track_fields(self.window).items():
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

    def swap(self, a: int, b: int, names: tuple[str, ...]) -> None:
        """Swap rows ``a`` and ``b`` of the arrays ``names``."""
        for name in names:
            arr = self.arrays[name]
            arr[[a, b]] = arr[[b, a]]
