"""Bright-disk candidates in one grey image: threshold, connected components, sub-pixel centres.

Pure: an array in, a list of ``Blob`` out. The threshold adapts to the frame (background level
and noise from a subsample), so exposure and ceiling brightness do not need tuning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class Blob:
    """A bright connected region: intensity-weighted centre (u, v) in pixels, and its size."""

    u: float
    v: float
    area: int
    radius: float  # sqrt(area / pi), pixels
    peak: float  # brightest grey level
    touches_border: bool
    fill: float  # area / bounding-box area (a disk: about pi/4)
    aspect: float  # long / short side of the bounding box


@dataclass(frozen=True)
class BlobParams:
    min_contrast: float = 40.0  # grey levels between background and the brightest spot
    threshold_fraction: float = 0.4  # threshold at background + this fraction of the contrast
    min_radius: float = 1.5  # pixels
    max_blobs: int = 64  # more than this many components: clutter or noise, keep the largest


def to_grey(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    if image.ndim == 3:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    return image


def find_blobs(grey: npt.NDArray[np.uint8], params: BlobParams = BlobParams()) -> tuple[list[Blob], str]:
    """Bright blobs of ``grey`` (H, W) uint8, largest first, and a note when there are none."""
    sample = grey[::4, ::4]
    background = float(np.median(sample))
    mad = float(np.median(np.abs(sample.astype(np.float32) - background)))
    noise = 1.4826 * mad
    peak = float(grey.max())
    contrast = peak - background
    if contrast < params.min_contrast:
        return [], f"no bright spot (contrast {contrast:.0f} < {params.min_contrast:.0f} grey levels)"
    threshold = background + max(params.threshold_fraction * contrast, 4.0 * noise)
    binary = (grey > threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    height, width = grey.shape
    order = sorted(range(1, n), key=lambda i: -int(stats[i, cv2.CC_STAT_AREA]))[: params.max_blobs]
    floor = background + max(3.0 * noise, 0.1 * contrast)
    blobs: list[Blob] = []
    for i in order:
        x, y, w, h, area = (int(v) for v in stats[i])
        radius = math.sqrt(area / math.pi)
        if radius < params.min_radius:
            continue
        # Weighted centre over the component grown by 2 px, so the anti-aliased rim counts.
        x0, y0 = max(x - 2, 0), max(y - 2, 0)
        x1, y1 = min(x + w + 2, width), min(y + h + 2, height)
        window = grey[y0:y1, x0:x1].astype(np.float32)
        own = labels[y0:y1, x0:x1]
        weights = np.clip(window - floor, 0.0, None) * ((own == i) | (own == 0))
        total = float(weights.sum())
        if total <= 0.0:
            continue
        ys, xs = np.mgrid[y0:y1, x0:x1]
        u = float((weights * xs).sum() / total)
        v = float((weights * ys).sum() / total)
        blobs.append(
            Blob(
                u=u, v=v, area=area, radius=radius, peak=float(window.max()),
                touches_border=x == 0 or y == 0 or x + w == width or y + h == height,
                fill=area / float(w * h), aspect=max(w, h) / float(min(w, h)),
            )
        )
    return blobs, "" if blobs else "no bright spot above the size limit"
