"""observer.homography: the H_image_to_world file, calibration from points, the paper's origin and
direction adjustment, and the Jacobian used for world velocities."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from observer.homography import (
    adjust_world_frame,
    apply_homography,
    calibrate_homography,
    homography_jacobian,
    load_homography,
    pixels_per_metre,
    reprojection_errors,
    save_homography,
)
from swarm.core.errors import CameraFileError, ConfigError
from swarm.sim.overhead import default_overhead_camera

H_TRUE = default_overhead_camera().H_image_to_world


def test_four_points_give_the_homography_back() -> None:
    img = np.array([[100.0, 400.0], [540.0, 410.0], [500.0, 60.0], [140.0, 70.0]])
    world = apply_homography(H_TRUE, img)
    H = calibrate_homography(img, world)
    assert np.allclose(H, H_TRUE, atol=1e-9)
    assert reprojection_errors(H, img, world).max() < 1e-9


def test_many_noisy_points_least_squares() -> None:
    rng = np.random.default_rng(4)
    img = rng.uniform([50, 30], [590, 450], (30, 2))
    world = apply_homography(H_TRUE, img) + rng.normal(0, 0.002, (30, 2))
    H = calibrate_homography(img, world)
    probe = rng.uniform([50, 30], [590, 450], (100, 2))
    assert np.abs(apply_homography(H, probe) - apply_homography(H_TRUE, probe)).max() < 0.004
    assert 0.001 < float(np.sqrt(np.mean(reprojection_errors(H, img, world) ** 2))) < 0.004


@pytest.mark.parametrize(("img", "world", "needle"), [
    ([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]], "at least 4"),
    ([[0, 0], [1, 1], [2, 2], [3, 3]], [[0, 0], [1, 0], [0, 1], [1, 1]], "on one line"),
    ([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 0], [1, 0], [0, 1]], "3 world points"),
])
def test_bad_calibration_input(img: list[list[float]], world: list[list[float]], needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        calibrate_homography(img, world)


def test_origin_and_direction_adjustment_is_rigid() -> None:
    origin, towards = (320.0, 240.0), (420.0, 200.0)
    H = adjust_world_frame(H_TRUE, origin, towards)
    assert np.allclose(apply_homography(H, [origin]), 0.0, atol=1e-12)
    d = apply_homography(H, [towards])[0]
    assert d[0] > 0 and abs(d[1]) < 1e-9
    probe = np.array([[100.0, 100.0], [500.0, 380.0], [320.0, 240.0]])
    old, new = apply_homography(H_TRUE, probe), apply_homography(H, probe)
    assert np.allclose(np.linalg.norm(old[0] - old[1]), np.linalg.norm(new[0] - new[1]))
    # still right-handed: the cross product's sign is kept
    a, b = old[1] - old[0], old[2] - old[0]
    c, e = new[1] - new[0], new[2] - new[0]
    assert np.sign(a[0] * b[1] - a[1] * b[0]) == np.sign(c[0] * e[1] - c[1] * e[0])
    only_origin = adjust_world_frame(H_TRUE, origin)
    assert np.allclose(apply_homography(only_origin, probe) - apply_homography(H_TRUE, probe),
                       -apply_homography(H_TRUE, [origin]))
    with pytest.raises(ConfigError, match="drag away"):
        adjust_world_frame(H_TRUE, origin, origin)


def test_jacobian_matches_finite_differences() -> None:
    p = np.array([[200.0, 300.0], [500.0, 80.0]])
    jac = homography_jacobian(H_TRUE, p)
    eps = 1e-4
    for j in range(2):
        step = np.zeros(2)
        step[j] = eps
        num = (apply_homography(H_TRUE, p + step) - apply_homography(H_TRUE, p - step)) / (2 * eps)
        assert np.allclose(jac[:, :, j], num, rtol=1e-6)
    assert 80 < pixels_per_metre(H_TRUE, (320.0, 240.0)) < 200


def test_file_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "H.yaml"
    save_homography(path, H_TRUE)
    assert path.read_text().startswith("H_image_to_world:")
    assert np.allclose(load_homography(path), H_TRUE, rtol=1e-10)


def test_calibrations_in_a_row_keep_the_original(tmp_path: Path) -> None:
    """The page's second calibration replaced the only backup; now the first file stays as .orig."""
    path = tmp_path / "H.yaml"
    save_homography(path, H_TRUE)
    moved = [H_TRUE + np.array([[0, 0, dx], [0, 0, 0], [0, 0, 0]]) for dx in (0.1, 0.2)]  # the origin moved
    for H in moved:
        save_homography(path, H, keep_previous=True)
    assert np.allclose(load_homography(path), moved[1])
    assert np.allclose(load_homography(f"{path}.bak"), moved[0])
    assert np.allclose(load_homography(f"{path}.orig"), H_TRUE)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["H.yaml", "H.yaml.bak", "H.yaml.orig"]  # no temporaries


@pytest.mark.parametrize(("text", "needle"), [
    ("robots: []\n", "H_image_to_world: \\[\\["),
    ("H_image_to_world: [[1, 0], [0, 1]]\n", "H_image_to_world: expected a list of 3 values"),
    ("H_image_to_world: [[1, 0, 0], [0, 1, 0], [0, 0, a]]\n", r"\[2\]\[2\]: expected a number, got 'a'"),
    ("H_image_to_world: [[1, 2, 0], [2, 4, 0], [0, 0, 0]]\n", "singular"),
    ("H_image_to_world: [[1, 0, 0], [0, 1, 0], [0, 0, .nan]]\n", r"\[2\]\[2\]: expected a finite number, got nan"),
    ("H_image_to_world: [[1, 0, 0], [0, 1, 0]\n", "not valid YAML"),
])
def test_bad_files(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "H.yaml"
    path.write_text(text)
    with pytest.raises(CameraFileError, match=needle) as err:
        load_homography(path)
    assert str(path) in str(err.value)
    with pytest.raises(CameraFileError, match="cannot read"):
        load_homography(tmp_path / "none.yaml")


def test_apply_is_the_homogeneous_map() -> None:
    u, v = 123.0, 321.0
    h = H_TRUE @ np.array([u, v, 1.0])
    assert np.allclose(apply_homography(H_TRUE, [[u, v]])[0], h[:2] / h[2])
    assert math.isfinite(float(apply_homography(H_TRUE, np.zeros((0, 2))).sum()))
