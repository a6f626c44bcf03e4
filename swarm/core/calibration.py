"""Chessboard calibration's pure parts: the board's size as given on a command line, and its inner
corners found in an image to a fraction of a pixel (OpenCV's findChessboardCorners, cornerSubPix).
Used by ``swarm calibrate camera`` and by the simulator's board views (``swarm.sim.chessboard``).
"""

from __future__ import annotations

import math
import re

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError


def parse_board(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise ConfigError(f"--board must be COLSxROWS inner corners, e.g. 9x6, got {text!r}")
    cols, rows = int(m.group(1)), int(m.group(2))
    if cols < 2 or rows < 2:
        raise ConfigError(f"--board needs at least 2x2 inner corners, got {cols}x{rows}")
    return cols, rows


def find_corners(grey: npt.NDArray[np.uint8], board: tuple[int, int]) -> npt.NDArray[np.float32] | None:
    """Sub-pixel inner corners (N, 1, 2) of the board in a grey image, or None if not found."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    found, corners = cv2.findChessboardCorners(grey, board, flags=flags)
    if not found or corners is None:
        return None
    pts = corners.reshape(-1, 2)
    cols = board[0]
    # half the smallest spacing between neighbours, so the search window never spans two corners
    grid = pts.reshape(-1, cols, 2)
    spacing = min(float(np.linalg.norm(np.diff(grid, axis=1), axis=2).min()),
                  float(np.linalg.norm(np.diff(grid, axis=0), axis=2).min()) if grid.shape[0] > 1 else math.inf)
    win = int(max(2, min(11, spacing / 2)))
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    refined = cv2.cornerSubPix(grey, corners.astype(np.float32), (win, win), (-1, -1), criteria)
    out: npt.NDArray[np.float32] = refined.astype(np.float32)
    return out
