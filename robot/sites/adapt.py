"""Learning a site's further references on its own: when a recognition is confident and the
lighting differs from every reference the site has, the image becomes one more reference. Pure.

A reference learned under C1 holds for a while as the light changes (robot.sites.features), but
not for ever: a site seen with its lamps dimmed, then off, then at dusk drifts away from it by
degrees. Each confident recognition on the way can keep the map up with it:

- **confident**: the strict rule named the site (so 2 of 3 templates agree on one displacement
  and one of them is found in no other site) with a score of at least ``confident`` and a lead of
  at least ``lead`` over the runner-up (any site, any score; none is the best lead);
- **the lighting differs** from every reference of the site: the image's brightness over a 4 x 3
  grid of blocks, in log, against the reference's, differs in its pattern (the largest block's
  difference from the mean difference) by more than ``change`` (0.25: a quarter more or less light
  on one part of the view than on the rest), or overall by more than 2 x ``change`` (the camera
  cannot make up 65 % more or less light);
- **bounded**: a site holds at most ``max_references`` (4); when it is full the oldest reference
  learned this way gives its place (one learned by hand never does).

What is learned is what a hand learning would store (robot.sites.learning, ``add``): the templates
chosen on the new image, the map's other references re-chosen where it shows theirs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from robot.sites.correlation import U8Image
from robot.sites.features import DEFAULT_FEATURES, Features
from robot.sites.learning import Learned, learn
from robot.sites.model import SitesMap
from robot.sites.recognition import Recognition
from swarm.core.errors import SitesError


@dataclass(frozen=True)
class AdaptPolicy:
    confident: float = 0.75  # the recognised site's score at least this
    lead: float = 0.1  # over the runner-up's score
    change: float = 0.25  # log brightness: how much the lighting must differ
    max_references: int = 4  # per site, hand-learned ones included

    def __post_init__(self) -> None:
        if not (-1.0 < self.confident < 1.0 and self.lead >= 0 and self.change > 0 and self.max_references >= 1):
            raise SitesError(f"adapt: confident in (-1, 1), lead >= 0, change > 0, max_references >= 1, got "
                             f"{self.confident}, {self.lead}, {self.change}, {self.max_references}")


def light_signature(image: U8Image) -> np.ndarray:
    """The log brightness of ``image`` over a 4 x 3 grid of blocks, (3, 4)."""
    blocks = cv2.resize(image.astype(np.float32), (4, 3), interpolation=cv2.INTER_AREA)
    out: np.ndarray = np.log(blocks + 4.0)
    return out


def lighting_change(image: U8Image, reference: U8Image) -> float:
    """How much the light on ``image`` differs from that on ``reference`` (same place), in log
    brightness: the larger of the pattern's change (largest block minus the mean change) and half
    the overall change."""
    d = light_signature(image) - light_signature(reference)
    mean = float(d.mean())
    return max(float(np.abs(d - mean).max()), abs(mean) / 2)


def confident(result: Recognition, policy: AdaptPolicy) -> bool:
    if result.site is None:
        return False
    score = result.scores.get(result.site)
    others = [v for name, v in result.scores.items() if name != result.site and v is not None]
    return score is not None and score >= policy.confident and (not others or score - max(others) >= policy.lead)


def wanted(sites_map: SitesMap, result: Recognition, image: U8Image, policy: AdaptPolicy) -> bool:
    """Whether ``image`` should become one more reference of the site ``result`` names (cheap: no
    learning); ``adapt`` learns it."""
    if not confident(result, policy) or result.site not in sites_map.sites:
        return False
    site = sites_map.sites[result.site]
    if min(lighting_change(image, ref.image) for ref in site.references) <= policy.change:
        return False
    return len(site.references) < policy.max_references or any(ref.adapted for ref in site.references)


def adapt(sites_map: SitesMap, result: Recognition, image: U8Image, policy: AdaptPolicy, *, shift: int,
          n: int | None = None, k: int | None = None, threshold: float = 0.6, camera: str = "", source: str = "",
          learned_at: str | None = None, features: Features = DEFAULT_FEATURES) -> Learned | None:
    """``sites_map`` with ``image`` as one more reference of the site ``result`` names, when the
    recognition is confident and the lighting differs from each of the site's references; else None.
    ``n`` templates of ``k`` pixels (default: as the site's first reference)."""
    if not wanted(sites_map, result, image, policy) or result.site is None:
        return None
    site = sites_map.sites[result.site]
    first = site.references[0].templates
    n = n or len(first) or 3
    k = k or (first[0].k if first else 64)
    refs = site.references
    if len(refs) >= policy.max_references:  # full: the oldest adapted one gives way (wanted: there is one)
        oldest = next(i for i, ref in enumerate(refs) if ref.adapted)
        refs = refs[:oldest] + refs[oldest + 1:]
        sites_map = replace(sites_map, sites={**sites_map.sites, site.name: replace(site, references=refs)})
    return learn(sites_map, site.name, image, n=n, k=k, shift=shift, threshold=threshold, mode="add",
                 camera=camera, source=source, learned_at=learned_at, adapted=True, features=features)
