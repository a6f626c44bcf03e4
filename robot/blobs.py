"""Bright-disk candidates in one grey image: coarse threshold and components, fine sub-pixel centres.

Pure: an array in, a list of ``Blob`` out. Coarse to fine, so the cost hardly grows with the
resolution: components are found on a strided view of the frame (a stride that keeps the
expected disk at least 2.5 pixels in radius), then each candidate is measured at full resolution in
its own window: area, bounding box, and an intensity-weighted centre that counts the
anti-aliased rim. The threshold adapts to the frame (background level and noise from a
subsample), so exposure and ceiling brightness need no tuning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

U8 = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class Blob:
    """A bright region: intensity-weighted centre (u, v) in full-resolution pixels, and its shape."""

    u: float
    v: float
    area: int  # full-resolution pixels above the threshold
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
    max_blobs: int = 64  # more components than this: keep the largest


def to_grey(image: U8) -> U8:
    if image.ndim == 3:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    return image


def stride_for(expected_radius_px: float | None) -> int:
    """The coarse stride that keeps a disk of this radius at least 2.5 coarse pixels in radius."""
    if not expected_radius_px:
        return 1
    return max(1, int(expected_radius_px / 2.5))


def background_and_noise(coarse: U8) -> tuple[float, float]:
    """Median grey level and noise sigma (median minus 16th percentile) from a subsample's histogram."""
    sample = coarse[:: max(1, coarse.shape[0] // 64), :: max(1, coarse.shape[1] // 64)]
    cdf = np.cumsum(np.bincount(sample.ravel(), minlength=256))
    n = float(cdf[-1])
    p16, p50 = (int(np.searchsorted(cdf, q * n)) for q in (0.16, 0.5))
    return float(p50), max(float(p50 - p16), 0.5)


def find_blobs(grey: U8, params: BlobParams = BlobParams(), stride: int = 1) -> tuple[list[Blob], str]:
    """Bright blobs of ``grey`` (H, W) uint8, largest first, and a note saying why when there are none."""
    height, width = grey.shape
    coarse = np.ascontiguousarray(grey[::stride, ::stride]) if stride > 1 else grey  # nearest-neighbour decimation
    background, noise = background_and_noise(coarse)
    peak = float(coarse.max())
    contrast = peak - background
    if contrast < params.min_contrast:
        return [], f"no bright spot (contrast {contrast:.0f} < {params.min_contrast:.0f} grey levels)"
    threshold = background + max(params.threshold_fraction * contrast, 4.0 * noise)
    _, binary = cv2.threshold(coarse, threshold, 255, cv2.THRESH_BINARY)
    # outer contours' boxes: an order of magnitude cheaper than labelling every pixel
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    boxes = sorted((cv2.boundingRect(c) for c in contours), key=lambda b: -b[2] * b[3])[: params.max_blobs]
    floor = round(background + max(3.0 * noise, 0.1 * contrast))
    min_area = math.pi * params.min_radius**2
    blobs: list[Blob] = []
    for x, y, w, h in boxes:
        # full-resolution window around the coarse component, with a margin for the rim
        m = stride + 2
        x0, y0 = max(x * stride - m, 0), max(y * stride - m, 0)
        x1, y1 = min((x + w) * stride + m, width), min((y + h) * stride + m, height)
        window = grey[y0:y1, x0:x1]
        _, above = cv2.threshold(window, threshold, 255, cv2.THRESH_BINARY)
        area = cv2.countNonZero(above)
        if area < min_area:
            continue
        bx, by, bw, bh = cv2.boundingRect(above)
        # centre weighted by the brightness above the floor: the anti-aliased rim counts
        moments = cv2.moments(cv2.subtract(window, floor))  # type: ignore[call-overload]  # scalar operand
        if moments["m00"] <= 0.0:
            continue
        blobs.append(Blob(
            u=x0 + moments["m10"] / moments["m00"], v=y0 + moments["m01"] / moments["m00"],
            area=area, radius=math.sqrt(area / math.pi), peak=float(cv2.minMaxLoc(window)[1]),
            touches_border=x0 + bx == 0 or y0 + by == 0 or x0 + bx + bw == width or y0 + by + bh == height,
            fill=area / float(bw * bh), aspect=max(bw, bh) / float(min(bw, bh)),
        ))
    return blobs, "" if blobs else "no bright spot above the size limit"
