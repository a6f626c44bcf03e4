"""A bank of constant-velocity Kalman filters in the image, one per track, all updated at once.

State of track i: ``x[i] = (u, v, du, dv)`` (pixels, pixels per second). The two image axes are
independent with the same dynamics and noise, so they share one 2x2 covariance per track,
stored as ``P[i] = (p_pos, p_cross, p_vel)``. Process noise is white acceleration of spectral
density ``q`` (px^2 / s^3); measurements are positions with variance ``r`` (px^2). Time steps
are in seconds, from the caller's timestamps.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def predict(x: FloatArray, P: FloatArray, dt: float, q: float) -> None:
    """Advance every filter by ``dt`` seconds, in place. x (N, 4), P (N, 3)."""
    if dt <= 0.0 or len(x) == 0:
        return
    x[:, 0] += dt * x[:, 2]
    x[:, 1] += dt * x[:, 3]
    a, b, c = P[:, 0].copy(), P[:, 1].copy(), P[:, 2].copy()
    P[:, 0] = a + 2.0 * dt * b + dt * dt * c + q * dt**3 / 3.0
    P[:, 1] = b + dt * c + q * dt * dt / 2.0
    P[:, 2] = c + q * dt


def innovation_sigma(P: FloatArray, r: float) -> FloatArray:
    """Standard deviation (px) of each track's predicted measurement, per axis: (N,)."""
    return np.asarray(np.sqrt(P[:, 0] + r))


def update(x: FloatArray, P: FloatArray, rows: npt.NDArray[np.int64], z: FloatArray, r: float) -> None:
    """Correct the filters ``rows`` with measured positions ``z`` (M, 2), in place."""
    if len(rows) == 0:
        return
    # the rows gathered once and written back once (each fancy-indexed += is a gather and a scatter)
    xs, Ps = x[rows], P[rows]
    a, b, c = Ps[:, 0], Ps[:, 1], Ps[:, 2]
    s = a + r
    k1, k2 = a / s, b / s
    innov = z - xs[:, :2]
    gain = np.column_stack([k1, k1, k2, k2])
    x[rows] = xs + gain * np.concatenate([innov, innov], axis=1)
    P[rows] = np.column_stack([a - k1 * a, b - k1 * b, c - k2 * b])


def initial_state(z: FloatArray, r: float, speed_sigma: float) -> tuple[FloatArray, FloatArray]:
    """New filters at measured positions ``z`` (M, 2): at rest, velocity uncertain by ``speed_sigma`` px/s."""
    m = len(z)
    x = np.zeros((m, 4))
    x[:, :2] = z
    P = np.empty((m, 3))
    P[:, 0] = r
    P[:, 1] = 0.0
    P[:, 2] = speed_sigma * speed_sigma
    return x, P
