"""The navigator's conversion of a pose covariance from B to G."""

from __future__ import annotations

import math

import numpy as np

from navigator.pose_conversion import rotate_covariance


def test_quarter_turn_swaps_x_and_y_variances() -> None:
    cov = [4e-6, 1e-7, 0.0, 1e-7, 1e-6, 0.0, 0.0, 0.0, 9e-6]
    out = np.array(rotate_covariance(cov, math.pi / 2)).reshape(3, 3)
    assert math.isclose(out[0, 0], 1e-6, rel_tol=1e-9) and math.isclose(out[1, 1], 4e-6, rel_tol=1e-9)
    assert math.isclose(out[2, 2], 9e-6) and np.allclose(out, out.T)


def test_rotation_keeps_the_eigenvalues() -> None:
    rng = np.random.default_rng(2)
    a = rng.normal(size=(3, 3))
    cov = a @ a.T
    out = np.array(rotate_covariance(list(cov.ravel()), 0.7)).reshape(3, 3)
    assert np.allclose(np.linalg.eigvalsh(out), np.linalg.eigvalsh(cov))
