"""What the correlation compares: the grey image itself, or structure that survives a change of
lighting. Pure.

The correlation coefficient ignores a gain and an offset over a template, not light that changes
*across* it (a lamp off on one side, daylight from a window) nor a dark frame where the sensor's
noise is as strong as the ceiling's contrast. Each kind maps a grey image (h, w) uint8 to another
(h, w) uint8 that templates are cut from and searched in:

- ``grey``: the image as it is (the paper);
- ``gradient``: the magnitude of the gradient of the log image (edges, in relative contrast: a
  gain cancels in the log), smoothed first (sigma 1.5 px) against the noise;
- ``local``: the image smoothed (sigma 1.5 px) minus its local mean, over its local standard
  deviation (both over a Gaussian window of sigma 12 px, computed at a quarter of the
  resolution): every region gets the same contrast, whatever light falls on it;
- ``lograd``: the log image smoothed (sigma 1.5 px), minus its local mean (sigma 12 px): a
  band-pass of the relative contrast, where a slow change of light (a ramp, a dimmer, the
  exposure) is a slowly varying offset, removed.

All scale with 320-pixel-wide images (sigmas in proportion to the width). Which kind holds best is
measured by ``bench/sites.py`` on every simulated lighting; the recogniser's default is the best.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

from robot.sites.correlation import U8Image

Features = Literal["grey", "gradient", "local", "lograd"]
FEATURES: tuple[Features, ...] = ("grey", "gradient", "local", "lograd")
DEFAULT_FEATURES: Features = "local"  # chosen by measurement on the sim: bench/sites.py
BRIGHT = 225  # grey at or above which a pixel is taken for a light source (lamps render at 250, disks 235)
SMOOTH_PX = 1.5  # at 320 px wide: against the sensor noise of a dark frame
LOCAL_PX = 12.0  # at 320 px wide: the window of the local mean (and deviation)
LAMP_LIGHT_PX = 32.0  # at 320 px wide: the scale of the light a lamp casts around it, divided out by lights_off


def structure_image(image: U8Image, kind: Features) -> U8Image:
    """``image`` (grey, (h, w) uint8) as ``kind`` sees it, (h, w) uint8."""
    if kind == "grey":
        return image
    scale = image.shape[1] / 320.0
    f = image.astype(np.float32)
    if kind in ("gradient", "lograd"):
        f = np.log(f + 4.0)
    smooth = cv2.GaussianBlur(f, (0, 0), SMOOTH_PX * scale)
    if kind == "gradient":
        gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)
        gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
        out = cv2.magnitude(gx, gy) * 200.0
    elif kind == "local":
        mean = _local_mean(smooth, LOCAL_PX * scale)
        var = _local_mean(smooth * smooth, LOCAL_PX * scale) - mean * mean
        out = 128.0 + 40.0 * (smooth - mean) / np.sqrt(np.maximum(var, 0.0) + 1.0)
    elif kind == "lograd":
        out = 128.0 + 400.0 * (smooth - _local_mean(smooth, LOCAL_PX * scale))
    else:
        raise ValueError(f"features must be one of {', '.join(FEATURES)}, got {kind!r}")
    result: U8Image = np.clip(out + 0.5, 0, 255).astype(np.uint8)
    return result


def _local_mean(f: np.ndarray, sigma: float) -> np.ndarray:
    """A Gaussian mean of sigma ``sigma`` px; from 8 px on computed at a quarter of the resolution
    (it is smooth at that scale) and brought back by linear interpolation, which is cheaper."""
    h, w = f.shape
    step = 4 if sigma >= 8 else 1
    if step == 1:
        return np.asarray(cv2.GaussianBlur(f, (0, 0), sigma))
    small = cv2.resize(f, (max(1, w // step), max(1, h // step)), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), sigma / step)
    return np.asarray(cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR))


def lights_off(image: U8Image) -> U8Image:
    """``image`` with its light sources (near-saturated pixels, and 2 px around them) filled in
    from their surroundings, and the light they cast around them divided out: the view as it may
    look with its lamps off. What a template shows of a lit lamp, and of the ceiling it lights
    beside it (brighter towards the tube, at the scale of a template), is decided by the lighting,
    not by the place, so a template is only told apart from another site's view if it is also
    told apart from that view with its lamps off.

    The light divided out is the image's brightness over the pixels that are not light sources,
    a Gaussian mean of sigma ``LAMP_LIGHT_PX`` (at 320 px wide), scaled to keep the mean grey:
    shading at that scale and above goes, edges and fixtures stay. An image without a light
    source is returned as it is (the same object)."""
    mask = cv2.dilate((image >= BRIGHT).astype(np.uint8), np.ones((5, 5), np.uint8))
    if not mask.any():
        return image
    filled = np.asarray(cv2.inpaint(image, mask, 3, cv2.INPAINT_TELEA), dtype=np.uint8).astype(np.float32)
    sigma = LAMP_LIGHT_PX * image.shape[1] / 320.0
    keep = (mask == 0).astype(np.float32)
    light = _local_mean(filled * keep, sigma) / np.maximum(_local_mean(keep, sigma), 1e-3)
    even = filled / np.maximum(light, 1.0) * float(np.mean(light))
    out: U8Image = np.clip(even + 0.5, 0, 255).astype(np.uint8)
    return out
