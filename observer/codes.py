"""Blink codes and keys: templates, circular cross-correlation, and the unique key-to-code mapping.

A key (blue, green) makes its LED blue for ``blue`` frames, then green for ``green`` frames,
repeating (period P = blue + green), from any phase. A blink code is what a track saw: one value
per frame, +1 blue, -1 green, 0 not seen. Codes are stored oldest first, the newest frame last.

Phases are counted at the newest frame: phase ``psi`` in [0, P) means the LED was at position
``psi`` of its period in the newest frame (blue when ``psi < blue``), so ``psi - k`` (mod P) k
frames earlier. The templates of every key at every phase are therefore fixed for a given window
length, whatever the absolute frame number, and the correlation of a code against all of them is
two matrix products.

The correlation coefficient is Pearson's, over the frames the code saw: 1 for a perfect match, 0
for a constant code (a steady lamp matches no key), whatever the key's duty cycle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment  # type: ignore[import-untyped]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BLUE, GREEN, UNSEEN = 1, -1, 0
_FORBIDDEN = 1e6  # assignment cost of a pair below the threshold


def key_pattern(blue: int, green: int) -> npt.NDArray[np.int8]:
    """One period of the key: ``blue`` times +1 then ``green`` times -1."""
    return np.array([BLUE] * blue + [GREEN] * green, dtype=np.int8)


def expected_colour(blue: int, green: int, psi: int) -> int:
    """+1 (blue) or -1 (green) at phase ``psi`` of a (blue, green) key."""
    return BLUE if psi % (blue + green) < blue else GREEN


@dataclass(frozen=True)
class KeyTemplates:
    """Every phase of every key over a window of ``window`` frames.

    ``matrix`` (R, window): row r is key ``key_of_row[r]`` at newest-frame phase ``phase_of_row[r]``;
    ``starts`` (n_keys,): first row of each key (rows of one key are contiguous).
    """

    window: int
    matrix: FloatArray
    key_of_row: IntArray
    phase_of_row: IntArray
    starts: IntArray

    @classmethod
    def build(cls, pairs: Sequence[tuple[int, int]], window: int) -> KeyTemplates:
        rows: list[npt.NDArray[np.int8]] = []
        keys: list[int] = []
        phases: list[int] = []
        starts: list[int] = []
        back = np.arange(window - 1, -1, -1)  # frames before the newest, oldest first
        for k, (blue, green) in enumerate(pairs):
            pattern = key_pattern(blue, green)
            period = blue + green
            starts.append(len(rows))
            for psi in range(period):
                rows.append(pattern[(psi - back) % period])
                keys.append(k)
                phases.append(psi)
        matrix = np.array(rows, dtype=np.float64).reshape(len(rows), window)
        return cls(window=window, matrix=matrix, key_of_row=np.array(keys, dtype=np.int64),
                   phase_of_row=np.array(phases, dtype=np.int64), starts=np.array(starts, dtype=np.int64))

    @property
    def n_keys(self) -> int:
        return len(self.starts)


def correlate(codes: npt.ArrayLike, templates: KeyTemplates) -> tuple[FloatArray, IntArray]:
    """Circular cross-correlation of each code against every key, best over the key's phases.

    ``codes`` (N, window) of +1 / -1 / 0 (oldest first). Returns the correlation matrix
    (N, n_keys), Pearson's coefficient over the frames each code saw (0 where the code or the
    template is constant over them), and the newest-frame phase of the best match (N, n_keys).
    """
    x = np.asarray(codes, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != templates.window:
        raise ValueError(f"codes must have shape (N, {templates.window}), got {x.shape}")
    seen = np.abs(x)
    n = seen.sum(axis=1, keepdims=True)  # (N, 1)
    sx = x.sum(axis=1, keepdims=True)
    sxy = x @ templates.matrix.T  # (N, R)
    sy = seen @ templates.matrix.T
    # x and the templates are +-1 where seen, so sum(x^2) = sum(y^2) = n
    var_x = n * n - sx * sx
    var_y = n * n - sy * sy
    denom = np.sqrt(np.maximum(var_x * var_y, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(denom > 1e-9, (n * sxy - sx * sy) / np.where(denom > 1e-9, denom, 1.0), 0.0)
    if r.shape[0] == 0:
        empty = np.zeros((0, templates.n_keys))
        return empty, empty.astype(np.int64)
    best = np.maximum.reduceat(r, templates.starts, axis=1)  # (N, n_keys)
    # phase of the best row of each key: mask other rows, argmax within each key's block
    phase = np.zeros(best.shape, dtype=np.int64)
    ends = [*templates.starts[1:], r.shape[1]]
    for k, (s, e) in enumerate(zip(templates.starts, ends)):
        phase[:, k] = templates.phase_of_row[s + np.argmax(r[:, s:e], axis=1)]
    return best, phase


def unique_mapping(ccm: npt.ArrayLike, threshold: float) -> list[tuple[int, int]]:
    """Pairs (row, column) of an optimal one-to-one mapping using only entries >= ``threshold``.

    Each row goes to at most one column and each column to at most one row; among the mappings
    with the most pairs, the one with the largest total correlation (the paper's KeyCorrThr rule).
    """
    m = np.asarray(ccm, dtype=np.float64)
    if m.size == 0:
        return []
    allowed = m >= threshold
    if not allowed.any():
        return []
    cost = np.where(allowed, -m, _FORBIDDEN)
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c]]


def pairwise_key_correlation(pairs: Sequence[tuple[int, int]], window: int) -> FloatArray:
    """(K, K): the best correlation of key i's code (any phase, ``window`` frames) against key j."""
    templates = KeyTemplates.build(pairs, window)
    best, _ = correlate(templates.matrix, templates)  # every phase of every key as a code
    out = np.maximum.reduceat(best, templates.starts, axis=0)
    np.fill_diagonal(out, 1.0)
    return np.maximum(out, out.T)
