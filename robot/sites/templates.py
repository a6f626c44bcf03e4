"""Automatic choice of a reference's templates. Pure.

The paper chose its templates by hand, on the neon tubes "because of the better contrast", and
lost its sites when the tubes were off. Here candidates are K x K windows on a grid (stride K/4)
and each gets

- **structure**: the standard deviation of a band-pass (difference of Gaussians) of the window,
  i.e. edges and fixtures; a smooth illumination gradient scores nothing;
- **no light sources**: a window within K/2 of a near-saturated pixel (a lit lamp, a projected
  beacon disk, a sunlit patch) is excluded while any other window is left: what a light source
  and its glow look like is decided by the lighting, not by the ceiling;
- **survives uneven light**: the window's correlation with itself under a light falling off by
  half across it (four directions; the worst counts): structure made of strong edges keeps
  rho near 1, faint or shading-made structure does not;
- **distinctiveness**: 1 - the highest correlation of the window elsewhere in its own reference
  (outside its main lobe, |dx| or |dy| > K/4): a window on the bare tile grid matches itself one
  tile away and is worth nothing; and 1 - its best correlation, within +-D of the same place, in
  the map's other references (``others``): a window that another site shows too (above T) cannot
  tell them apart, and is taken only when nothing else is left.

The score is structure x survival^4 x distinctiveness^2; templates are taken greedily by score
without overlapping each other. (Measuring distinctiveness only for the windows best by the other
two terms was tried: it let decoys through.)
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterator

import cv2
import numpy as np

from robot.sites.correlation import U8Image, correlation_map, window_match
from robot.sites.features import BRIGHT, DEFAULT_FEATURES, Features, lights_off, structure_image
from robot.sites.model import Template

__all__ = ["BRIGHT", "choose_templates", "structure_map"]


def structure_map(image: U8Image, k: int) -> np.ndarray:
    """Band-pass energy: the std of a difference of Gaussians over every k x k window, (h-k+1, w-k+1)."""
    f = image.astype(np.float32)
    dog = cv2.GaussianBlur(f, (0, 0), 1.0) - cv2.GaussianBlur(f, (0, 0), 4.0)
    mean = cv2.boxFilter(dog, -1, (k, k), normalize=True, borderType=cv2.BORDER_CONSTANT)
    sq = cv2.boxFilter(dog * dog, -1, (k, k), normalize=True, borderType=cv2.BORDER_CONSTANT)
    var = np.maximum(sq - mean * mean, 0.0)
    h, w = image.shape
    o = k // 2  # boxFilter centres its window: shift to top-left indexing
    out: np.ndarray = np.sqrt(var)[o:o + h - k + 1, o:o + w - k + 1]
    return out


def _survival(patch: np.ndarray, ramps: np.ndarray) -> float:
    """The worst correlation coefficient of ``patch`` (k, k) with itself under each light fall-off
    of ``ramps`` (m, k, k): near 1 for strong structure, low for faint or shading-made structure."""
    a = patch - patch.mean()
    lit = patch[None] * ramps
    b = lit - lit.mean(axis=(1, 2), keepdims=True)
    den = np.sqrt(float(np.sum(a * a)) * np.sum(b * b, axis=(1, 2)))
    rho = np.where(den > 0, np.sum(a[None] * b, axis=(1, 2)) / np.maximum(den, 1e-12), 0.0)
    return float(max(0.0, rho.min()))


def choose_templates(
    image: U8Image, n: int, k: int, shift: int, *, others: tuple[U8Image, ...] = (), threshold: float = 0.6,
    features: Features = DEFAULT_FEATURES,
) -> list[Template]:
    """Up to ``n`` templates of ``k`` x ``k`` pixels for the grey reference ``image`` (h, w).

    ``shift`` is D (the search half-width); ``others`` are the map's other references (same size);
    a window found in one of them with rho above ``threshold`` (T) is taken only when nothing else is left.
    Distinctiveness is judged on what recognition compares (``features``), against the other
    references as they are and with their lamps off (``lights_off``), as recognition's rule 3.
    """
    h, w = image.shape
    if not (2 <= k <= min(w, h)):
        raise ValueError(f"template size {k} must be between 2 and the image's smaller side {min(w, h)}")
    stride = max(1, k // 4)
    margin = min(shift // 4, (w - k) // 2, (h - k) // 2)
    xs = list(range(margin, w - k - margin + 1, stride)) or [(w - k) // 2]
    ys = list(range(margin, h - k - margin + 1, stride)) or [(h - k) // 2]
    struct = structure_map(image, k)
    bright = cv2.dilate((image >= BRIGHT).astype(np.uint8), np.ones((5, 5), np.uint8))
    bright_count = cv2.integral(bright)
    # distinctiveness is judged at about 320 pixels wide: as telling, and 16x cheaper at 640
    step = max(1, w // 320)
    ks = max(2, k // step)
    lobe = max(1, ks // 4)
    ramp = np.linspace(1.0, 0.5, k)
    ramps = np.stack([np.broadcast_to(r, (k, k)) for r in (ramp[None, :], ramp[::-1][None, :], ramp[:, None],
                                                             ramp[::-1][:, None])])
    compared = structure_image(image, features)
    small_compared: U8Image = compared if step == 1 else np.asarray(
        cv2.resize(compared, (w // step, h // step), interpolation=cv2.INTER_AREA), dtype=np.uint8)
    unlit = structure_image(lights_off(image), features)
    against = []
    for other in others:
        dark_other = lights_off(other)
        against += [structure_image(x, features) for x in ((other,) if dark_other is other else (other, dark_other))]
    # the cheap terms first, then distinctiveness
    first: list[tuple[bool, float, int, int]] = []
    for y in ys:
        for x in xs:
            s = float(struct[y, x])
            if s <= 0.0:
                continue
            survival = _survival(image[y:y + k, x:x + k].astype(np.float64), ramps)
            lit = bool(bright_count[y + k, x + k] - bright_count[y, x + k] - bright_count[y + k, x]
                       + bright_count[y, x] > 0)
            first.append((lit, s * survival**4, x, y))
    first.sort(key=lambda c: (c[0], -c[1]))

    def worst_self(x: int, y: int) -> float:  # the window's best correlation elsewhere in its own reference
        xs_, ys_ = x // step, y // step
        rho = correlation_map(small_compared, np.ascontiguousarray(small_compared[ys_:ys_ + ks, xs_:xs_ + ks]))
        rho[max(0, ys_ - lobe):ys_ + lobe + 1, max(0, xs_ - lobe):xs_ + lobe + 1] = -1.0
        return float(rho.max()) if rho.size else 0.0

    def found_elsewhere(x: int, y: int) -> float:  # its best correlation near the same place in other sites
        patches = [np.ascontiguousarray(compared[y:y + k, x:x + k])]
        dark = np.ascontiguousarray(unlit[y:y + k, x:x + k])
        if not np.array_equal(dark, patches[0]):
            patches.append(dark)
        best = 0.0
        for other in against:
            for patch in patches:
                m = window_match(other, patch, x, y, shift)
                if m is not None:
                    best = max(best, m.rho)
        return best

    # windows free of light sources and not found in other sites first, then by score; in that order,
    # lazily (the same order as scoring every window, at a fraction of the correlations)
    order = _best_first(first, worst_self, found_elsewhere, threshold)
    seen: list[tuple[int, int]] = []

    def ranked() -> Iterator[tuple[int, int]]:
        yield from seen
        for xy in order:
            seen.append(xy)
            yield xy

    chosen: list[Template] = []
    for x, y in ranked():
        if len(chosen) == n:
            break
        if all(abs(x - t.x) >= k or abs(y - t.y) >= k for t in chosen):
            chosen.append(Template(x, y, k))
    for x, y in ranked():  # too few disjoint windows: allow half overlaps
        if len(chosen) == n:
            break
        if all(abs(x - t.x) >= k // 2 or abs(y - t.y) >= k // 2 for t in chosen):
            chosen.append(Template(x, y, k))
    return chosen


def _best_first(first: list[tuple[bool, float, int, int]], worst_self: Callable[[int, int], float],
                found_elsewhere: Callable[[int, int], float], threshold: float) -> Iterator[tuple[int, int]]:
    """The windows (x, y) of ``first`` ((lit, pre-score, x, y), in its order) in the order of
    (lit or found elsewhere above ``threshold``, -pre x distinct^2), ties in ``first``'s order.

    A window's distinctiveness costs correlations, so each is computed only when the window could
    be next: a heap of keys that only grow as they are refined (pre, then pre x (1 - worst_self)^2,
    then the exact score; flags only turn true), so the window on top with an exact key is next.
    """
    heap: list[tuple[bool, float, int, int, float]] = [(lit, -pre, i, 0, 0.0) for i, (lit, pre, _, _) in
                                                       enumerate(first)]
    heapq.heapify(heap)
    while heap:
        _, _, i, level, worst = heapq.heappop(heap)
        lit, pre, x, y = first[i]
        if level == 2:
            yield x, y
        elif level == 0:
            w = worst_self(x, y)
            heapq.heappush(heap, (lit, -(pre * (1.0 - max(w, 0.0)) ** 2), i, 1, w))
        else:
            elsewhere = found_elsewhere(x, y)
            distinct = 1.0 - max(worst, elsewhere, 0.0)
            heapq.heappush(heap, (lit or elsewhere > threshold, -(pre * distinct**2), i, 2, worst))
