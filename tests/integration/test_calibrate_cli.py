"""`swarm calibrate camera` as README.md's "Real hardware" says, on synthetic chessboard views of a known camera.

A planar board is posed in front of the camera (seeded poses, kept whole in view by checking its
corners through cv2.projectPoints) and drawn by warping a board image through the homography
K [r1 r2 t], rendered at twice the resolution and averaged down so edges are anti-aliased. A
distorted camera is rendered by remapping every pixel through cv2.undistortPoints instead.
"""

from __future__ import annotations

import functools
import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from swarm.core.calibration import find_corners
from swarm.core.camera import load_camera_info
from swarm.core.testing import ROOT, swarm_cli

BOARD = (9, 6)  # inner corners
SQUARE = 0.025  # m
SIZE = (640, 480)
K_TRUE = np.array([[520.0, 0.0, 322.0], [0.0, 515.0, 238.0], [0.0, 0.0, 1.0]])
D_TRUE = np.array([-0.12, 0.05, 0.0, 0.0, 0.0])
PX, MARGIN, SS = 40, 40, 2  # board image: pixels per square, white border; supersampling


def board_grid() -> np.ndarray:
    cols, rows = BOARD
    grid = np.zeros((rows * cols, 3), np.float64)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * SQUARE
    return grid


def board_image() -> np.ndarray:
    cols, rows = BOARD
    tex = np.full(((rows + 1) * PX + 2 * MARGIN, (cols + 1) * PX + 2 * MARGIN), 255, np.uint8)
    for j in range(rows + 1):
        for i in range(cols + 1):
            if (i + j) % 2 == 0:
                tex[MARGIN + j * PX:MARGIN + (j + 1) * PX, MARGIN + i * PX:MARGIN + (i + 1) * PX] = 0
    return tex


# board image pixel (u, v, 1) -> board plane metres (X, Y, 1): inner corner (0, 0) on the pixel edge
TEX_TO_BOARD = np.array([[SQUARE / PX, 0.0, (0.5 - MARGIN - PX) * SQUARE / PX],
                         [0.0, SQUARE / PX, (0.5 - MARGIN - PX) * SQUARE / PX], [0.0, 0.0, 1.0]])


def supersampled(k: np.ndarray) -> np.ndarray:
    k2 = k.copy()
    k2[0, 0] *= SS
    k2[1, 1] *= SS
    k2[0, 2] = (k[0, 2] + 0.5) * SS - 0.5
    k2[1, 2] = (k[1, 2] + 0.5) * SS - 0.5
    return k2


def poses(n: int, rng: np.random.Generator, dist: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Tilted board poses whose corners all project at least 15 px inside the image."""
    centre = np.array([(BOARD[0] - 1) / 2 * SQUARE, (BOARD[1] - 1) / 2 * SQUARE, 0.0])
    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < n:
        rvec = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5)])
        rot, _ = cv2.Rodrigues(rvec)
        tvec = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06), rng.uniform(0.4, 0.6)]) - rot @ centre
        uv, _ = cv2.projectPoints(board_grid(), rvec, tvec, K_TRUE, dist)
        uv = uv.reshape(-1, 2)
        if (uv.min(axis=0) > 15).all() and (uv.max(axis=0) < np.array(SIZE) - 15).all():
            out.append((rvec, tvec))
    return out


def finish(big: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    image = cv2.resize(big, SIZE, interpolation=cv2.INTER_AREA).astype(np.float64)
    return np.clip(image + rng.normal(0.0, 2.0, image.shape), 0, 255).astype(np.uint8)


def render_pinhole(rvec: np.ndarray, tvec: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    rot, _ = cv2.Rodrigues(rvec)
    board_to_image = supersampled(K_TRUE) @ np.column_stack((rot[:, 0], rot[:, 1], tvec))
    big = cv2.warpPerspective(board_image(), board_to_image @ TEX_TO_BOARD, (SIZE[0] * SS, SIZE[1] * SS),
                              flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=110)
    return finish(big, rng)


@functools.cache
def undistorted_rays() -> np.ndarray:
    """Homogeneous normalized rays (3, N) of every supersampled pixel of the distorted camera (pose-free)."""
    us, vs = np.meshgrid(np.arange(SIZE[0] * SS, dtype=np.float64), np.arange(SIZE[1] * SS, dtype=np.float64))
    pix = np.column_stack((us.ravel(), vs.ravel())).reshape(-1, 1, 2)
    n = cv2.undistortPoints(pix, supersampled(K_TRUE), D_TRUE).reshape(-1, 2)
    return np.vstack((n.T, np.ones(len(n))))


def render_distorted(rvec: np.ndarray, tvec: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    rot, _ = cv2.Rodrigues(rvec)
    # ray -> board plane -> board image pixel, for every pixel at once
    ray_to_tex = np.linalg.inv(TEX_TO_BOARD) @ np.linalg.inv(np.column_stack((rot[:, 0], rot[:, 1], tvec)))
    tex = ray_to_tex @ undistorted_rays()
    shape = (SIZE[1] * SS, SIZE[0] * SS)
    map_u = (tex[0] / tex[2]).reshape(shape).astype(np.float32)
    map_v = (tex[1] / tex[2]).reshape(shape).astype(np.float32)
    big = cv2.remap(board_image(), map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=110)
    return finish(big, rng)


@pytest.fixture(scope="module")
def views(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[str]]:
    folder = tmp_path_factory.mktemp("chessboard")
    rng = np.random.default_rng(2023)
    out: dict[str, list[str]] = {"pinhole": [], "distorted": [], "blank": []}
    for i, (rvec, tvec) in enumerate(poses(10, rng, np.zeros(5))):
        out["pinhole"].append(str(folder / f"pin{i:02d}.png"))
        cv2.imwrite(out["pinhole"][-1], render_pinhole(rvec, tvec, rng))
    for i, (rvec, tvec) in enumerate(poses(6, rng, D_TRUE)):
        out["distorted"].append(str(folder / f"dist{i:02d}.png"))
        cv2.imwrite(out["distorted"][-1], render_distorted(rvec, tvec, rng))
    for i in range(2):
        out["blank"].append(str(folder / f"blank{i}.png"))
        cv2.imwrite(out["blank"][-1], rng.integers(90, 160, (SIZE[1], SIZE[0]), dtype=np.uint8))
    return out


def calibrate(*args: str) -> dict:
    result = swarm_cli("calibrate", "camera", *args)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_the_renderer_puts_corners_where_project_points_says() -> None:
    rng = np.random.default_rng(2023)
    (rvec, tvec), = poses(1, rng, np.zeros(5))
    image = render_pinhole(rvec, tvec, rng)
    found = find_corners(image, BOARD)
    assert found is not None
    expected, _ = cv2.projectPoints(board_grid(), rvec, tvec, K_TRUE, np.zeros(5))
    assert np.abs(found.reshape(-1, 2) - expected.reshape(-1, 2)).max() < 0.15


def test_intrinsics_recovered_within_1_percent(views: dict[str, list[str]], tmp_path: Path) -> None:
    out = tmp_path / "cam.yaml"
    images = views["pinhole"][:5] + views["blank"][:1] + views["pinhole"][5:]
    line = calibrate(*images, "--board", "9x6", "--square", str(SQUARE), "--out", str(out), "--h-cam", "0.07")
    assert line["views_used"] == 10 and line["views_skipped"] == 1 and line["out"] == str(out)
    assert 0 < line["rms_px"] < 0.3
    info = load_camera_info(out)
    k = info.K
    for got, want in ((k[0, 0], 520.0), (k[1, 1], 515.0), (k[0, 2], 322.0), (k[1, 2], 238.0)):
        assert got == pytest.approx(want, rel=0.01)
    print(f"\ncalibration: fx {k[0, 0]:.2f} fy {k[1, 1]:.2f} cx {k[0, 2]:.2f} cy {k[1, 2]:.2f} rms {line['rms_px']} px")
    assert (info.width, info.height) == SIZE
    assert info.h_cam == 0.07
    assert info.distortion[4] == 0.0  # k3 fixed
    raw = yaml.safe_load(out.read_text())
    assert raw["distortion_model"] == "plumb_bob"
    p = np.array(raw["projection_matrix"]["data"]).reshape(3, 4)
    assert np.array_equal(p[:, :3], k) and np.array_equal(p[:, 3], np.zeros(3))


def test_distortion_recovered_and_k3_on_request(views: dict[str, list[str]], tmp_path: Path) -> None:
    out = tmp_path / "dist.yaml"
    calibrate(*views["distorted"], "--board", "9x6", "--square", str(SQUARE), "--out", str(out))
    info = load_camera_info(out)
    assert info.K[0, 0] == pytest.approx(520.0, rel=0.01) and info.K[1, 2] == pytest.approx(238.0, rel=0.01)
    assert info.distortion[0] == pytest.approx(D_TRUE[0], abs=0.02)
    assert info.distortion[4] == 0.0
    assert info.h_cam is None
    with_k3 = tmp_path / "k3.yaml"
    calibrate(*views["distorted"], "--board", "9x6", "--square", str(SQUARE), "--out", str(with_k3), "--k3")
    assert load_camera_info(with_k3).distortion[4] != 0.0


def bad_cases(views: dict[str, list[str]], tmp_path: Path) -> list[tuple[list[str], int, str]]:
    good = views["pinhole"][:4]
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((240, 320), np.uint8))
    out = str(tmp_path / "c.yaml")
    common = ["--square", "0.025", "--out", out]
    return [
        ([*good, "--board", "9by6", *common], 1, "--board must be COLSxROWS"),
        ([*good, "--board", "1x6", *common], 1, "at least 2x2"),
        ([*good, "--board", "9x6", "--square", "-1", "--out", out], 1, "--square must be a positive"),
        ([*good, "--board", "9x6", *common, "--h-cam", "nan"], 1, "--h-cam must be"),
        ([*good, str(tmp_path / "missing.png"), "--board", "9x6", *common], 1, "cannot read image"),
        ([*views["blank"], views["pinhole"][0], "--board", "9x6", *common], 1, "found in 1 of 3 image(s)"),
        ([*good, "--board", "7x5", *common], 1, "found in 0 of 4"),
        ([*good, str(small), "--board", "9x6", *common], 1, "the first was 640x480"),
        ([*good, "--board", "9x6", "--square", "0.025", "--out", str(tmp_path / "no" / "c.yaml")], 1, "does not exist"),
        ([*good, "--square", "0.025", "--out", out], 2, "required: --board"),
    ]


def test_bad_input_is_one_clear_line(views: dict[str, list[str]], tmp_path: Path) -> None:
    cases = bad_cases(views, tmp_path)
    procs = [subprocess.Popen([sys.executable, "-m", "swarm", "calibrate", "camera", *args], cwd=ROOT,
                              stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for args, _, _ in cases]  # all at once: each is mostly interpreter start-up
    for proc, (args, code, needle) in zip(procs, cases):
        _, stderr = proc.communicate(timeout=30)
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert proc.returncode == code, (args, stderr)
        assert len(lines) == 1 and needle in lines[0], (args, stderr)
        assert "Traceback" not in stderr
    assert not (tmp_path / "c.yaml").exists()


def test_calibrate_needs_its_target() -> None:
    result = swarm_cli("calibrate")
    assert result.returncode == 2 and "TARGET" in result.stderr
    result = swarm_cli("calibrate", "lens")
    assert result.returncode == 2 and "invalid choice: 'lens'" in result.stderr


def test_angles_sanity() -> None:
    # the poses tilt the board by up to ~35 degrees, enough to separate focal length from distance
    rng = np.random.default_rng(2023)
    tilts = [math.degrees(float(np.linalg.norm(r[:2]))) for r, _ in poses(10, rng, np.zeros(5))]
    assert max(tilts) > 25
