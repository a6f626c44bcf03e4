"""Bright spots in one overhead frame: intensity threshold and components, coarse to fine.

Pure: a BGR array in, ``Spots`` out. As in the paper's beacon detection: bright objects by
intensity thresholding and connected components, each with its centre and its mean colour in a
small region around the centre. Spurious spots (lamps, reflections) are expected; identification
removes them later.

Coarse to fine, so the cost hardly grows with the resolution: the frame is turned grey (one
vectorised pass), decimated (nearest neighbour, a stride that keeps an LED about two coarse
pixels in radius) and thresholded, and the components' outer contours give candidate boxes. A box much larger than
one LED (a lamp, a glow, or two robots' LEDs whose halos touch) is split at full resolution into
its bright cores (components at a level halfway to its peak). Each candidate is then measured at
full resolution in a window around it, all candidates at once (one gather): the
intensity-weighted centre of its bright core (pixels above 30 % of the way from the threshold to
the window's peak, so a neighbour's halo pulls it less), and its colour: the mean (B, G, R) of the
pixels within 1.75 LED radii of that centre that no channel clips (a saturated core is white
whatever the LED's colours; the halo around it mixes them as light does, linearly) and that are
nearer its centre than the nearest other spot's (a neighbour's halo is the neighbour's).

The threshold adapts to the frame: the background level (median of a subsample) plus the larger
of ``min_contrast`` and a multiple of the noise, so exposure needs no tuning.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from scipy.spatial.distance import cdist  # type: ignore[import-untyped]

from swarm.core.errors import ConfigError

U8Image = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]
GREY_WEIGHTS = np.array([0.114, 0.587, 0.299], dtype=np.float32)  # B, G, R as cv2's BGR2GRAY
SATURATED = 250.0  # a channel at or above this level is clipped
COLOUR_RADII = 1.75  # LED radii around the centre over which a spot's colour is measured


@dataclass(frozen=True)
class SpotParams:
    led_radius_px: float = 4.0  # apparent LED radius (the renderer's default at 640 px wide)
    min_contrast: float = 70.0  # grey levels above the background
    noise_factor: float = 6.0  # ... or this many noise sigmas, whichever is larger
    max_spots: int = 256  # more components than this: keep the largest
    split_factor: float = 3.2  # a component wider than this many LED radii is split at a higher level

    def __post_init__(self) -> None:
        if not self.led_radius_px > 0.5:
            raise ConfigError(f"led_radius_px must be > 0.5 pixels, got {self.led_radius_px}")
        if not self.min_contrast > 0:
            raise ConfigError(f"min_contrast must be positive, got {self.min_contrast}")
        if self.max_spots < 1:
            raise ConfigError(f"max_spots must be >= 1, got {self.max_spots}")

    @property
    def stride(self) -> int:
        return max(1, int(self.led_radius_px / 2.0))


@dataclass(frozen=True, eq=False)
class Spots:
    """Spots of one frame: centres ``uv`` (N, 2) in full-resolution pixels (u right, v down),
    mean colours ``bgr`` (N, 3) in 0..255, ``peak`` grey (N,), ``area`` (N,) pixels above the
    threshold (estimated from the coarse pass), and the ``threshold`` used."""

    uv: FloatArray
    bgr: FloatArray
    peak: FloatArray
    area: FloatArray
    threshold: float

    def __len__(self) -> int:
        return len(self.uv)

    @classmethod
    def empty(cls, threshold: float = 0.0) -> Spots:
        z = np.zeros((0,))
        return cls(uv=np.zeros((0, 2)), bgr=np.zeros((0, 3)), peak=z, area=z.copy(), threshold=threshold)


def find_spots(frame_bgr: U8Image, params: SpotParams) -> Spots:
    """The bright spots of ``frame_bgr`` (H, W, 3) uint8, largest first."""
    if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3 or frame_bgr.dtype != np.uint8:
        raise ValueError(f"frame must be (H, W, 3) uint8 BGR, got {frame_bgr.shape} {frame_bgr.dtype}")
    s = params.stride
    full_grey = np.asarray(cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    grey = _decimate(full_grey, s)
    # rows of the coarse frame: the median for the background, neighbours' differences for the
    # noise (a textured floor must not count as noise)
    sample = grey[:: max(1, grey.shape[0] // 12), :: max(1, grey.shape[1] // 160)].astype(np.int16)
    background = _median_of_small_ints(sample.ravel())
    noise = 1.4826 / math.sqrt(2.0) * _median_of_small_ints(np.abs(np.diff(sample[::2], axis=1)).ravel())
    threshold = min(background + max(params.min_contrast, params.noise_factor * noise), 250.0)
    if float(grey.max()) <= threshold:
        return Spots.empty(threshold)
    _, binary = cv2.threshold(grey, threshold, 255, cv2.THRESH_BINARY)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return Spots.empty(threshold)
    boxes = np.array([cv2.boundingRect(c) for c in contours], dtype=np.float64).reshape(-1, 4)
    if len(boxes) > params.max_spots:
        boxes = boxes[np.argsort(-boxes[:, 2] * boxes[:, 3], kind="stable")[: params.max_spots]]
    # coarse box centre in full-resolution pixels: a coarse pixel i covers [i*s, i*s + s)
    centre = np.column_stack([(boxes[:, 0] + boxes[:, 2] / 2) * s - 0.5, (boxes[:, 1] + boxes[:, 3] / 2) * s - 0.5])
    r = params.led_radius_px
    big = np.flatnonzero(np.maximum(boxes[:, 2], boxes[:, 3]) * s > params.split_factor * r)
    if len(big):  # a lamp, a glow, or lights so close that their halos merged: split them at a higher level
        extra = [_split(full_grey, grey, boxes[i], s, threshold, params) for i in big]
        keep = np.ones(len(centre), dtype=bool)
        keep[big] = False
        centre = np.vstack([centre[keep], *extra])
        boxes = np.vstack([boxes[keep], *[np.repeat(boxes[i:i + 1], len(e), axis=0) for i, e in zip(big, extra)]])
    half = max(2, math.ceil(1.5 * r) + s // 2)  # covers the spot wherever in its coarse box the centre is
    patch, cols, rows = _gather(frame_bgr, centre, half)
    grey_patch = patch @ GREY_WEIGHTS  # (N, K, K)
    peak = grey_patch.max(axis=(1, 2))
    # the centre of the bright core: a floor part way up to the peak keeps most of a neighbour's halo out
    floor = (threshold + 0.3 * (peak - threshold)).astype(np.float32)
    weight = np.maximum(grey_patch - floor[:, None, None], np.float32(0.0))
    total = weight.sum(axis=(1, 2))
    ok = total > 0
    safe = np.where(ok, total, 1.0)
    cu = np.where(ok, (weight.sum(axis=1) * cols).sum(axis=1) / safe, centre[:, 0])
    cv = np.where(ok, (weight.sum(axis=2) * rows).sum(axis=1) / safe, centre[:, 1])
    # once more from the pixels within 1.5 LED radii of that centre: a glare's slope or a neighbour in
    # the window pulls the centre less (a mean shift's step)
    near = ((cols - cu[:, None])[:, None, :] ** 2 + (rows - cv[:, None])[:, :, None] ** 2) <= (1.5 * r) ** 2
    weight = weight * near
    total = weight.sum(axis=(1, 2))
    ok2 = total > 0
    safe = np.where(ok2, total, 1.0)
    cu = np.where(ok2, (weight.sum(axis=1) * cols).sum(axis=1) / safe, cu)
    cv = np.where(ok2, (weight.sum(axis=2) * rows).sum(axis=1) / safe, cv)
    uv = np.column_stack([cu, cv])
    gap = cdist(uv, uv) if len(cu) > 1 else None
    if gap is not None:
        # one light found twice (its own component, and a core in the window of a large one next to
        # it, a glare's): centres that converged within half an LED radius are one spot, the first kept
        twins = gap < 0.5 * r
        if int(np.count_nonzero(twins)) > len(cu):  # beyond the diagonal (cheap: most frames have none)
            keep = ~np.triu(twins, k=1).any(axis=0)
            patch, cols, rows, boxes = patch[keep], cols[keep], rows[keep], boxes[keep]
            peak, cu, cv, gap, uv = peak[keep], cu[keep], cv[keep], gap[keep][:, keep], uv[keep]
    d2 = (cols - cu[:, None])[:, None, :] ** 2 + (rows - cv[:, None])[:, :, None] ** 2
    # the colour from the pixels no channel of which is clipped: light adds, so their mean is linear in
    # the mix of colours an exposure saw (a saturated core is white whatever the mix)
    # (the max of three slices: numpy's reduce over a last axis of 3 costs several times more)
    unclipped = np.maximum(np.maximum(patch[..., 0], patch[..., 1]), patch[..., 2]) < SATURATED
    disk = (d2 <= (COLOUR_RADII * r) ** 2) & unclipped
    if gap is not None and len(cu) > 1:  # a neighbour's halo is its own: its nearer pixels are left out
        np.fill_diagonal(gap, np.inf)
        nearest = gap.argmin(axis=1)
        close = np.flatnonzero(gap[np.arange(len(cu)), nearest] <= 2 * COLOUR_RADII * r)
        if len(close):
            j = nearest[close]
            d2_other = ((cols[close] - cu[j, None])[:, None, :] ** 2 + (rows[close] - cv[j, None])[:, :, None] ** 2)
            disk[close] &= d2[close] < d2_other
    few = disk.sum(axis=(1, 2)) < 3
    if few.any():  # a spot clipped all over: its plain disk
        disk[few] = d2[few] <= r * r
    n_disk = np.maximum(disk.sum(axis=(1, 2)), 1)
    n, k = disk.shape[:2]
    bgr = np.matmul(disk.reshape(n, 1, k * k).astype(np.float32), patch.reshape(n, k * k, 3))[:, 0] / n_disk[:, None]
    area = boxes[:, 2] * boxes[:, 3] * (s * s) * (math.pi / 4)
    return Spots(uv=uv, bgr=bgr.astype(np.float64), peak=peak.astype(np.float64),
                 area=area, threshold=threshold)


def _decimate(grey: U8Image, s: int) -> U8Image:
    """Every ``s``-th pixel of every ``s``-th row: what ``cv2.resize(..., INTER_NEAREST)`` to (W // s, H // s)
    picks, exactly. The frame is turned grey first and then decimated (the same pixels as decimating
    the colour frame first, since grey is per pixel): a grey conversion of the whole frame and a
    strided copy cost half what a colour resize does, and ``_split`` reuses the full grey frame.
    Where ``s`` does not divide the frame's size, resize's sampling is not a plain stride: resize
    itself."""
    if s == 1:
        return grey
    height, width = grey.shape
    if height % s or width % s:
        return np.asarray(cv2.resize(grey, (width // s, height // s), interpolation=cv2.INTER_NEAREST),
                          dtype=np.uint8)
    return np.ascontiguousarray(grey[::s, ::s])


def _split(full_grey: U8Image, coarse: U8Image, box: FloatArray, s: int, threshold: float, params: SpotParams
           ) -> FloatArray:
    """Centres (M, 2) of the bright cores inside one large coarse box, at full resolution (at least
    one: the box's centre): the components at a level halfway between the threshold and the box's
    peak (a lamp's or a glare's core, or each of two lights whose halos touch), and every light
    the size of an LED standing ``min_contrast / 2`` above its surroundings (a white top-hat: the
    grey level above the window's opening by a disk wider than an LED, on the coarse frame
    ``coarse``: the same disk costs a tenth there), which finds an LED on a glare's slope that the
    halfway level drowns in the glare."""
    height, width = full_grey.shape
    x0, y0 = max(int(box[0]) * s - s, 0), max(int(box[1]) * s - s, 0)
    x1, y1 = min(int(box[0] + box[2]) * s + s, width), min(int(box[1] + box[3]) * s + s, height)
    grey = full_grey[y0:y1, x0:x1]
    level = threshold + 0.5 * (float(grey.max()) - threshold)
    _, binary = cv2.threshold(grey, level, 255, cv2.THRESH_BINARY)
    # contours, not connectedComponentsWithStats: several times cheaper on a small window
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    found = [(x0 + x + w / 2 - 0.5, y0 + y + h / 2 - 0.5) for x, y, w, h in map(cv2.boundingRect, contours)
             if w * h >= 2]
    size = 2 * math.ceil(1.5 * params.led_radius_px / s) + 1
    cx0, cy0 = max(int(box[0]) - 1, 0), max(int(box[1]) - 1, 0)
    window = coarse[cy0:int(box[1] + box[3]) + 1, cx0:int(box[0] + box[2]) + 1]
    tophat = cv2.morphologyEx(window, cv2.MORPH_TOPHAT, _disk(size))
    _, small = cv2.threshold(tophat, 0.5 * params.min_contrast, 255, cv2.THRESH_BINARY)
    _, bright = cv2.threshold(window, threshold, 255, cv2.THRESH_BINARY)  # and bright in its own right
    small = cv2.bitwise_and(small, bright)
    contours, _ = cv2.findContours(small, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    reach = params.led_radius_px
    for x, y, w, h in map(cv2.boundingRect, contours):
        u, v = (cx0 + x + w / 2) * s - 0.5, (cy0 + y + h / 2) * s - 0.5  # a coarse pixel i covers [i s, i s + s)
        if all(math.hypot(u - fu, v - fv) > reach for fu, fv in found):
            found.append((u, v))
    if not found:
        return np.array([[x0 + (x1 - x0) / 2 - 0.5, y0 + (y1 - y0) / 2 - 0.5]])
    return np.array(found, dtype=np.float64)


@functools.lru_cache(maxsize=8)
def _disk(size: int) -> npt.NDArray[np.uint8]:
    """An elliptical structuring element ``size`` pixels wide."""
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)), dtype=np.uint8)


def _median_of_small_ints(values: npt.NDArray[np.int16]) -> float:
    """The median of non-negative integers below 256 (a histogram: much faster than a sort)."""
    counts = np.bincount(values, minlength=256)
    return float(np.searchsorted(np.cumsum(counts), (len(values) + 1) / 2))


def _gather(frame: U8Image, centre: FloatArray, half: int
            ) -> tuple[npt.NDArray[np.float32], FloatArray, FloatArray]:
    """Windows of ``frame`` around each centre: (N, K, K, 3) float32 (K = 2 half + 1), and the
    pixel columns and rows of each window (N, K), clipped to the image."""
    height, width = frame.shape[:2]
    offsets = np.arange(-half, half + 1)
    # np.minimum/np.maximum: np.clip costs several times more on small arrays
    cols = np.minimum(np.maximum(np.rint(centre[:, 0]).astype(np.int64)[:, None] + offsets, 0), width - 1)  # (N, K)
    rows = np.minimum(np.maximum(np.rint(centre[:, 1]).astype(np.int64)[:, None] + offsets, 0), height - 1)
    flat = (rows[:, :, None] * width + cols[:, None, :]).ravel()
    k = len(offsets)
    patch = np.take(frame.reshape(-1, 3), flat, axis=0).reshape(len(centre), k, k, 3).astype(np.float32)
    return patch, cols.astype(np.float64), rows.astype(np.float64)
