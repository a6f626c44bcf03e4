"""The ceiling's texture under the beacon: tiles drawn once, then warped into each frame.

The texture is a grey image over a rectangle of G (``extent``, metres) at ``m_per_px``; a frame's
ceiling is that texture seen through the frame's homography (``swarm.sim.pixel_geometry``):
``warpPerspective`` without lens distortion, ``remap`` of the precomputed undistortion grid with it.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.geometry import FloatArray
from swarm.sim.pixel_geometry import PixelGeometry

U8Image = npt.NDArray[np.uint8]
Extent = tuple[float, float, float, float]  # x_min, y_min, x_max, y_max in G, metres


def make_ceiling_texture(
    extent: Extent, m_per_px: float, *, level: float, tile_m: float, rng: np.random.Generator
) -> U8Image:
    """A tiled ceiling over ``extent``: mean grey ``level``, shading and grain from ``rng``, joints
    every ``tile_m`` metres."""
    x_min, y_min, x_max, y_max = extent
    w = int(np.ceil((x_max - x_min) / m_per_px))
    h = int(np.ceil((y_max - y_min) / m_per_px))
    shade = rng.normal(0.0, 1.0, size=(max(h // 100, 2), max(w // 100, 2))).astype(np.float32)
    tex = level + 6.0 * cv2.resize(shade, (w, h), interpolation=cv2.INTER_CUBIC)
    tex += rng.normal(0.0, 2.0, size=(h, w)).astype(np.float32)  # fine grain of the tiles
    xs = x_min + (np.arange(w) + 0.5) * m_per_px
    ys = y_min + (np.arange(h) + 0.5) * m_per_px
    line = 0.012  # tile joints, metres wide
    on_x = (np.mod(xs, tile_m) < line)[None, :]
    on_y = (np.mod(ys, tile_m) < line)[:, None]
    tex = np.where(on_x | on_y, tex - 18.0, tex)
    out: U8Image = np.clip(tex, 0, 255).astype(np.uint8)
    return out


def world_to_texture(extent: Extent, m_per_px: float) -> FloatArray:
    """The matrix (3, 3) from points of G to pixels of a texture over ``extent`` (homogeneous)."""
    return np.array(
        [[1 / m_per_px, 0.0, -extent[0] / m_per_px - 0.5], [0.0, 1 / m_per_px, -extent[1] / m_per_px - 0.5], [0, 0, 1]]
    )


def warp_texture(texture: U8Image, n2t: FloatArray, pixels: PixelGeometry) -> U8Image:
    """The frame (height, width) of ``texture`` seen through ``n2t``, the homography from the
    camera's normalized coordinates to texture pixels; edges replicated beyond the texture."""
    size = (pixels.width, pixels.height)
    if pixels.grid is None:
        pix2tex = n2t @ pixels.K_inv
        warped = cv2.warpPerspective(
            texture, pix2tex, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE,
        )
        return np.asarray(warped, dtype=np.uint8)
    x, y = pixels.grid
    den = n2t[2, 0] * x + n2t[2, 1] * y + n2t[2, 2]
    map_x = ((n2t[0, 0] * x + n2t[0, 1] * y + n2t[0, 2]) / den).astype(np.float32)
    map_y = ((n2t[1, 0] * x + n2t[1, 1] * y + n2t[1, 2]) / den).astype(np.float32)
    remapped = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(remapped, dtype=np.uint8)
