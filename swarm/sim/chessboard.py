"""Chessboard views through the simulated overhead camera's lens, for ``swarm calibrate camera``.

``chessboard_views(camera)`` renders a printed board held at varied poses in front of the camera
(pure, seeded): every image pixel is undistorted (the lens, plumb_bob), turned into a ray, met with
the board's plane and coloured by the square it hits (2x2 supersampled), with sensor noise. What
``swarm calibrate camera`` fits on them should be the camera's own K and distortion.

    python -m swarm.sim.chessboard OUT_DIR [--views 14] [--seed 0] [--board 9x6] [--square 0.04]

writes OUT_DIR/view_00.png ... and OUT_DIR/true_camera.yaml (the sim's overhead camera file).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.calibration import parse_board
from swarm.core.camera import dump_camera_info
from swarm.core.errors import ConfigError
from swarm.sim.overhead_camera import OverheadCamera, sim_overhead_camera
from swarm.sim.profiles import layer_sim_config

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]
SUPER = 2  # supersampling per axis


def _rotation(rx: float, ry: float, rz: float) -> FloatArray:
    out, _ = cv2.Rodrigues(np.array([rx, ry, rz], dtype=np.float64))
    return np.asarray(out, dtype=np.float64)


def board_poses(camera: OverheadCamera, board: tuple[int, int], square: float, views: int,
                rng: np.random.Generator) -> list[tuple[FloatArray, FloatArray]]:
    """(R, t) of the board in the camera frame per view: spread over the image (corners too, where
    the lens bends most), tilted up to ~35 degrees, filling a third to a half of the image's width."""
    if camera.K is None:
        raise ConfigError("chessboard views need the camera's intrinsics K")
    K = np.asarray(camera.K)
    cols, rows = board
    width_m = (cols + 1) * square
    out = []
    for i in range(views):
        fu = (i % 4 + 0.5) / 4 if i < 12 else float(rng.uniform(0.3, 0.7))
        fv = (i // 4 % 3 + 0.5) / 3 if i < 12 else float(rng.uniform(0.3, 0.7))
        u = camera.width * (0.2 + 0.6 * fu) + float(rng.normal(0, 8))
        v = camera.height * (0.2 + 0.6 * fv) + float(rng.normal(0, 8))
        px_wide = camera.width * float(rng.uniform(0.32, 0.48))
        z = K[0, 0] * width_m / px_wide
        R = _rotation(float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.3, 0.3)))
        centre_b = np.array([(cols - 1) * square / 2, (rows - 1) * square / 2, 0.0])
        centre_c = z * np.linalg.solve(K, np.array([u, v, 1.0]))
        out.append((R, centre_c - R @ centre_b))
    return out


def render_view(camera: OverheadCamera, R: FloatArray, t: FloatArray, board: tuple[int, int], square: float,
                rays: FloatArray, rng: np.random.Generator, noise_sigma: float = 1.5) -> U8Image:
    """One grey view of the board at pose (R, t); ``rays`` (H*S, W*S, 3) are the pixels' undistorted rays."""
    cols, rows = board
    n = R[:, 2]
    denom = rays @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = float(n @ t) / denom
    pts = rays * lam[..., None] - t
    bx, by = pts @ R[:, 0], pts @ R[:, 1]
    on_paper = (lam > 0) & (bx > -2 * square) & (bx < (cols + 1) * square) & (by > -2 * square) & (
        by < (rows + 1) * square)
    in_squares = (bx > -square) & (bx < cols * square) & (by > -square) & (by < rows * square)
    parity = (np.floor(bx / square) + np.floor(by / square)) % 2 == 0
    grey = np.full(bx.shape, 70.0)
    grey[on_paper] = 215.0
    grey[on_paper & in_squares & parity] = 30.0
    h, w = camera.height, camera.width
    img = grey.reshape(h, SUPER, w, SUPER).mean(axis=(1, 3))
    img = img + rng.normal(0.0, noise_sigma, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def pixel_rays(camera: OverheadCamera) -> FloatArray:
    """Undistorted rays (H*S, W*S, 3) (z = 1, camera frame) of the supersamples of every image pixel."""
    if camera.K is None:
        raise ConfigError("chessboard views need the camera's intrinsics K")
    offs = (np.arange(SUPER) + 0.5) / SUPER - 0.5
    us = (np.arange(camera.width)[:, None] + offs[None, :]).ravel()
    vs = (np.arange(camera.height)[:, None] + offs[None, :]).ravel()
    grid = np.stack(np.meshgrid(us, vs), axis=-1).reshape(-1, 2)
    und = camera.undistort(grid)
    rays = np.c_[und, np.ones(len(und))] @ np.linalg.inv(np.asarray(camera.K)).T
    return rays.reshape(len(vs), len(us), 3)


def chessboard_views(camera: OverheadCamera, *, board: tuple[int, int] = (9, 6), square: float = 0.04,
                     views: int = 14, seed: int = 0, noise_sigma: float = 1.5) -> list[U8Image]:
    """``views`` grey images of a ``board`` (inner corners, cols x rows) chessboard of ``square``
    metres seen through ``camera`` (its K and lens distortion)."""
    if views < 1 or min(board) < 2 or not (square > 0 and math.isfinite(square)):
        raise ConfigError(f"chessboard views: need views >= 1, a board of >= 2x2 inner corners and a positive "
                          f"square, got {views}, {board}, {square}")
    rng = np.random.default_rng([seed, 41])
    rays = pixel_rays(camera)
    return [render_view(camera, R, t, board, square, rays, rng, noise_sigma)
            for R, t in board_poses(camera, board, square, views, rng)]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarm.sim.chessboard", description=(__doc__ or "").strip(),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", type=Path, metavar="OUT_DIR")
    p.add_argument("--views", type=int, default=14)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--board", default="9x6", help="inner corners COLSxROWS (default 9x6)")
    p.add_argument("--square", type=float, default=0.04, help="side of a square, m (default 0.04)")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="sim config overrides, e.g. profile=ideal")
    args = p.parse_args(argv)
    try:
        camera = sim_overhead_camera(layer_sim_config(overrides=args.overrides))
        images = chessboard_views(camera, board=parse_board(args.board), square=args.square, views=args.views,
                                  seed=args.seed)
        args.out.mkdir(parents=True, exist_ok=True)
        for i, img in enumerate(images):
            cv2.imwrite(str(args.out / f"view_{i:02d}.png"), img)
        (args.out / "true_camera.yaml").write_text(dump_camera_info(camera.camera_info()))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{len(images)} views and true_camera.yaml in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
