"""The correlation coefficient and the three searches of the site-localization paper. Pure.

The correlation coefficient of two equal-sized grey patches is the zero-mean normalised
cross-correlation rho = sum((a - mean a)(b - mean b)) / sqrt(sum (a - mean a)^2 sum (b - mean b)^2),
in [-1, 1], unchanged by any gain g > 0 and offset o applied to either patch (a -> g a + o).
OpenCV's ``matchTemplate(..., TM_CCOEFF_NORMED)`` computes exactly this at every placement of a
template in an image (through DFTs when the template is large), which is why it is used here.

Pixel positions are the image frame I of docs/conventions.md: x = column (u), y = row (v); a
template's position is its top-left pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

U8Image = npt.NDArray[np.uint8]
F32Image = npt.NDArray[np.float32]


@dataclass(frozen=True)
class Match:
    """The best placement of a patch: its correlation ``rho`` and top-left pixel (x, y) in the image."""

    rho: float
    x: int
    y: int


def correlation_map(image: U8Image | F32Image, template: U8Image | F32Image) -> F32Image:
    """rho at every placement of ``template`` (k_h, k_w) in ``image`` (h, w): shape (h-k_h+1, w-k_w+1).

    Placements where the image or the template has no contrast get 0 (no evidence), not NaN.
    """
    h, w = image.shape[:2]
    k_h, k_w = template.shape[:2]
    if float(cv2.meanStdDev(template)[1][0, 0]) < 1e-3:  # OpenCV answers 1 everywhere for a flat template
        return np.zeros((max(h - k_h + 1, 0), max(w - k_w + 1, 0)), np.float32)
    out: F32Image = np.asarray(cv2.matchTemplate(image, template, cv2.TM_CCOEFF_NORMED), dtype=np.float32)
    cv2.patchNaNs(out, 0.0)
    result: F32Image = np.clip(out, -1.0, 1.0, out=out)
    return result


def correlation(a: U8Image | F32Image, b: U8Image | F32Image) -> float:
    """rho of two patches of the same shape (0 when either is flat)."""
    if a.shape != b.shape:
        raise ValueError(f"patches must have the same shape, got {a.shape} and {b.shape}")
    return float(correlation_map(a, b)[0, 0])


def best_match(image: U8Image, template: U8Image) -> Match:
    """Method S's search: the template over the whole image; the highest rho and where."""
    rho_map = correlation_map(image, template)
    _, rho, _, (x, y) = cv2.minMaxLoc(rho_map)
    return Match(float(rho), int(x), int(y))


def window_match(image: U8Image, template: U8Image, x: int, y: int, shift: int) -> Match | None:
    """Method S2's search (the paper's S'): only placements within +-``shift`` pixels along x and
    along y of (x, y), clipped to the image. None when no placement fits in the image."""
    k_h, k_w = template.shape[:2]
    h, w = image.shape[:2]
    x0, y0 = max(x - shift, 0), max(y - shift, 0)
    x1, y1 = min(x + shift, w - k_w), min(y + shift, h - k_h)  # last top-left placements allowed
    if x1 < x0 or y1 < y0:
        return None
    window = image[y0:y1 + k_h, x0:x1 + k_w]
    rho_map = correlation_map(window, template)
    _, rho, _, (bx, by) = cv2.minMaxLoc(rho_map)
    return Match(float(rho), x0 + int(bx), y0 + int(by))


def shifted_match(image: U8Image, reference: U8Image, shift: int) -> Match:
    """Method F: the whole reference compared with the image at every shift within +-``shift``.

    The reference's centre (its border of ``shift`` pixels cut off, so every shift compares the
    same number of pixels) is placed at each shift; (x, y) of the result is the shift itself.
    """
    if image.shape != reference.shape:
        raise ValueError(f"image {image.shape} and reference {reference.shape} must have the same shape")
    h, w = reference.shape[:2]
    d = max(0, min(shift, (w - 1) // 2, (h - 1) // 2))
    core = reference[d:h - d, d:w - d]
    rho_map = correlation_map(image, core)
    _, rho, _, (bx, by) = cv2.minMaxLoc(rho_map)
    return Match(float(rho), int(bx) - d, int(by) - d)


def half(image: U8Image) -> U8Image:
    """The image at half resolution (area averaging): the coarse level of S2's search."""
    h, w = image.shape[:2]
    out: U8Image = np.asarray(cv2.resize(image, (w // 2, h // 2), interpolation=cv2.INTER_AREA), dtype=np.uint8)
    return out


def coarse_to_fine_match(
    image: U8Image, image_half: U8Image, template: U8Image, template_half: U8Image, x: int, y: int, shift: int
) -> Match | None:
    """S2's search, coarse to fine: the half-resolution template over the half-resolution window of
    +-shift/2 around (x/2, y/2), then the template itself within +-2 pixels of the coarse peak, at
    full resolution. Its rho is the full-resolution correlation there: never above what the
    exhaustive ``window_match`` finds, so it can only make a template NIL, never accept more."""
    coarse = window_match(image_half, template_half, x // 2, y // 2, max(1, shift // 2))
    if coarse is None:
        return window_match(image, template, x, y, shift)
    return window_match(image, template, 2 * coarse.x, 2 * coarse.y, 2)
