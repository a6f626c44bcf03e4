"""Homing at a site: where the robot stands against the site's learned pose, from the shifts of the
site's templates in its view (S2 finds them). Pure apart from OpenCV's correlation.

The robot learned the site standing at its pose L; every template is a patch of the ceiling seen
from L. Standing at P near L, the robot sees the same ceiling points elsewhere in its image: each
template's match moved by (dx, dy) pixels. Through the upward camera's model
(``UpwardCamera.pixels_to_ceiling``, conventions.md: u to the robot's front, v to its left) a
template's centre gives a ceiling point in L's robot frame, and its match the same point in P's;
the rigid 2-D transform that takes the second set onto the first (least squares,
``swarm.core.geometry.fit_rigid_2d``) is
P in L's frame. Shifts are refined to a fraction of a pixel (a parabola through the correlation
around S2's peak, ``refined_shift``): a pixel is about a centimetre on a ceiling 2.6 m above a
320-pixel-wide camera.

    offset = site_offset(recognizer, view, "s3", camera, ceiling_height=2.70)
    if offset is not None:      # P in L's frame: drive by its inverse, measure again
        ...
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from robot.sites.correlation import correlation_map, half
from robot.sites.features import structure_image
from robot.sites.recognition import Recognizer, SiteScore
from swarm.core.camera import UpwardCamera
from swarm.core.geometry import Pose2, fit_rigid_2d

U8Image = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Offset:
    """The robot's pose in the site's learned pose frame (m, rad), from ``templates`` matched
    templates, with the rms of their residuals (m) after the fit."""

    pose: Pose2
    templates: int
    rms_m: float


def refined_shift(image: U8Image, patch: U8Image, x: int, y: int) -> tuple[float, float] | None:
    """The sub-pixel top-left placement of ``patch`` around the integer peak (x, y) in ``image``
    (both as recognition compares them): a parabola through the correlation at the peak and its
    two neighbours, along x and along y. None at the image's edge or when (x, y) is no peak."""
    k_h, k_w = patch.shape[:2]
    h, w = image.shape[:2]
    if x < 1 or y < 1 or x + k_w + 1 > w or y + k_h + 1 > h:
        return None
    rho = correlation_map(image[y - 1:y + k_h + 1, x - 1:x + k_w + 1], patch)  # (3, 3), the peak in the middle
    if float(rho[1, 1]) < float(rho.max()):
        return None

    def vertex(minus: float, centre: float, plus: float) -> float:
        curve = minus - 2.0 * centre + plus
        return 0.0 if curve >= 0 else float(np.clip(0.5 * (minus - plus) / curve, -0.5, 0.5))

    return x + vertex(float(rho[1, 0]), float(rho[1, 1]), float(rho[1, 2])), \
        y + vertex(float(rho[0, 1]), float(rho[1, 1]), float(rho[2, 1]))


def site_offset(recognizer: Recognizer, image: U8Image, site: str, camera: UpwardCamera, *,
                ceiling_height: float, min_templates: int = 2, score: SiteScore | None = None) -> Offset | None:
    """The robot's pose in ``site``'s learned pose frame from the grey view ``image`` (the map's
    size; ``camera``: the upward camera at that size): the site's best reference's matched
    templates (non-NIL under the recogniser's rule), their shifts refined, fitted rigidly. None
    when fewer than ``min_templates`` (at least 2) matched. ``score``: the site's score in a
    recognition of this very image (``Recognition.details``), when there is one: not computed again."""
    feat = structure_image(image, recognizer.params.features)
    if score is None:
        score = recognizer.site_score(feat, site, half(feat) if recognizer.halves else None)
    if score.score is None:
        return None
    ref = recognizer.map.sites[site].references[score.reference]
    learned, now = [], []
    for t, ts, patch in zip(ref.templates, score.templates, recognizer.patches[site][score.reference]):
        if ts.score is None:
            continue
        x, y = t.x + ts.dx, t.y + ts.dy
        fine = refined_shift(feat, patch, x, y)
        fx, fy = fine if fine is not None else (float(x), float(y))
        mid = (t.k - 1) / 2.0
        learned.append((t.x + mid, t.y + mid))
        now.append((fx + mid, fy + mid))
    if len(learned) < max(2, min_templates):
        return None
    in_learned = camera.pixels_to_ceiling(np.array(learned), ceiling_height)  # ceiling points in L's frame
    in_now = camera.pixels_to_ceiling(np.array(now), ceiling_height)  # the same points in P's frame
    now_in_learned, rms = fit_rigid_2d(in_now, in_learned)  # P's frame onto L's: P in L
    return Offset(now_in_learned, len(learned), rms)
