"""Recognition: template scores, the NIL rules, a site's score and the decision. Pure.

Template score (the paper): s = rho when rho > T and the best match lies within D pixels of the
learned position along x and along y, else NIL. Method F compares the whole reference at every
shift within +-D (one score per reference); S searches each template over the whole image (a far
peak is NIL); S2 searches only the +-D window (the paper's S').

Two rules combine template scores into a site's score and pick the answer (docs/sites.md):

- ``paper``: a site's score is the mean of its non-NIL template scores; the best site wins;
  "no site" when every site is NIL.
- ``strict`` (the default): a wrong site is worse than no site, so
  1. *one displacement*: the robot moved the whole view, so the matched templates of a reference
     must agree on their shift (within ``agree`` pixels); those that disagree are NIL;
  2. *enough templates*: at least ``min_share`` of the reference's templates (2 of 3) must be left,
     else the reference is NIL;
  3. *something only this site has*: at least one of them must be distinctive, i.e. not also
     found (rho > T - ``distinct_margin`` within +-D) in another site's reference: templates on what look-alike sites
     share (the same lamps, grilles and tile grid) vouch for a group of sites, never for one,
     and an unknown place with the same fixtures matches only those;
  4. a site's score is the best of its references' means of the templates left;
  5. *a margin*: the best site must beat the runner-up by ``margin``, else the answer is no site
     (ambiguous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from robot.sites.correlation import U8Image, best_match, coarse_to_fine_match, half, shifted_match, window_match
from robot.sites.features import DEFAULT_FEATURES, FEATURES, Features, lights_off, structure_image
from robot.sites.model import SitesMap, Template

Method = Literal["F", "S", "S2"]
Rule = Literal["paper", "strict"]
METHODS: tuple[Method, ...] = ("F", "S", "S2")


@dataclass(frozen=True)
class Params:
    method: Method = "S2"
    threshold: float = 0.6  # T
    shift: int = 32  # D, pixels
    rule: Rule = "strict"
    min_share: float = 2 / 3  # strict: share of a reference's templates that must match
    margin: float = 0.05  # strict: best site's lead over the runner-up
    distinct_margin: float = 0.0  # strict: a distinct template correlates at most T - this elsewhere
    pyramid: bool = True  # S2: search coarse to fine (half resolution, then +-2 px), else exhaustively
    agree: int = 8  # strict: pixels within which matched templates' shifts must agree (a 1.3 deg
    #   heading error moves templates 100 px apart by 4.5 px relative to each other)
    features: Features = DEFAULT_FEATURES  # what is correlated (robot.sites.features)
    contest: bool = True  # strict: no site while another site's distinctive template matches as well

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of F, S, S2, got {self.method!r}")
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {', '.join(FEATURES)}, got {self.features!r}")
        if not (math.isfinite(self.threshold) and -1.0 <= self.threshold < 1.0):
            raise ValueError(f"threshold T must be in [-1, 1), got {self.threshold}")
        if self.shift < 0:
            raise ValueError(f"shift D must be >= 0 pixels, got {self.shift}")
        if not 0.0 <= self.min_share <= 1.0 or self.margin < 0 or self.agree < 0:
            raise ValueError(f"min_share in [0, 1], margin and agree >= 0, got {self.min_share}, "
                             f"{self.margin}, {self.agree}")


@dataclass(frozen=True)
class TemplateScore:
    rho: float  # best correlation found (whatever the rules say)
    dx: int  # best match minus learned position, pixels
    dy: int
    score: float | None  # the template's score, None = NIL
    why: str = ""  # why NIL: "low", "far", "outside", "inconsistent", "skipped"
    distinct: bool = True  # not found in another site's reference (strict rule 3)


@dataclass(frozen=True)
class SiteScore:
    name: str
    score: float | None
    reference: int = 0  # which reference gave it
    templates: tuple[TemplateScore, ...] = ()


@dataclass(frozen=True)
class Recognition:
    site: str | None
    scores: dict[str, float | None]
    reason: str = ""  # why no site: "all NIL" or "ambiguous: A 0.81, B 0.79"
    details: tuple[SiteScore, ...] = field(default=(), repr=False)


def template_score(
    image: U8Image, patch: U8Image, t: Template, params: Params,
    halves: tuple[U8Image, U8Image] | None = None,
) -> TemplateScore:
    """One template's score under ``params.method`` (S or S2); ``halves`` = (image, template) at half
    resolution, for S2's coarse-to-fine search."""
    d, thr = params.shift, params.threshold
    if params.method == "S":
        m = best_match(image, patch)
    else:
        found = (coarse_to_fine_match(image, halves[0], patch, halves[1], t.x, t.y, d) if halves is not None
                 else window_match(image, patch, t.x, t.y, d))
        if found is None:
            return TemplateScore(0.0, 0, 0, None, "outside")
        m = found
    dx, dy = m.x - t.x, m.y - t.y
    if abs(dx) > d or abs(dy) > d:
        return TemplateScore(m.rho, dx, dy, None, "far")
    if not m.rho > thr:
        return TemplateScore(m.rho, dx, dy, None, "low")
    return TemplateScore(m.rho, dx, dy, m.rho)


def consistent(scores: list[TemplateScore], agree: int) -> list[TemplateScore]:
    """Scores with the non-NIL ones that disagree with the largest agreeing group set NIL."""
    live = [i for i, s in enumerate(scores) if s.score is not None]
    best: list[int] = []
    for i in live:
        group = [j for j in live if abs(scores[j].dx - scores[i].dx) <= agree
                 and abs(scores[j].dy - scores[i].dy) <= agree]
        if len(group) > len(best) or (len(group) == len(best) and
                                       sum(scores[j].rho for j in group) > sum(scores[j].rho for j in best)):
            best = group
    return [s if s.score is None or i in best else replace(s, score=None, why="inconsistent")
            for i, s in enumerate(scores)]


class Recognizer:
    """Recognizes images against a map under fixed ``params``; the map's templates are cut once.

    For the strict rule it finds, once, the templates shared with another site (rule 3).
    """

    def __init__(self, sites_map: SitesMap, params: Params) -> None:
        self.map = sites_map
        self.params = params
        self.images = {name: [structure_image(ref.image, params.features) for ref in site.references]
                       for name, site in sites_map.sites.items()}  # the references as compared
        self.patches = {
            name: [[np.ascontiguousarray(img[t.y:t.y + t.k, t.x:t.x + t.k]) for t in ref.templates]
                   for ref, img in zip(site.references, self.images[name])]
            for name, site in sites_map.sites.items()
        }
        self.halves: dict[str, list[list[U8Image]]] = {}
        if params.method == "S2" and params.pyramid:
            for name, site in sites_map.sites.items():
                self.halves[name] = []
                for ref, img in zip(site.references, self.images[name]):
                    small = half(img)
                    self.halves[name].append([np.ascontiguousarray(small[t.y // 2:t.y // 2 + t.k // 2,
                                                                         t.x // 2:t.x // 2 + t.k // 2])
                                              for t in ref.templates])
        self.shared: dict[str, list[list[bool]]] = {
            name: [[False] * len(ref.templates) for ref in site.references] for name, site in sites_map.sites.items()
        }
        if params.rule == "strict" and params.method != "F":
            self._find_shared()

    def _find_shared(self) -> None:
        """Rule 3: a template is shared when it is found (rho > T - distinct_margin within +-D) in
        another site's reference, or in that reference with its lamps off (``lights_off``), or when
        it is with the lamps of its own reference off: a lit lamp tells places apart only while it
        is lit."""
        p = self.params
        dark = {name: [structure_image(lights_off(ref.image), p.features) for ref in site.references]
                for name, site in self.map.sites.items()}
        for name, site in self.map.sites.items():
            others = [img for other in self.map.sites if other != name
                      for pair in zip(self.images[other], dark[other]) for img in pair]
            for i, ref in enumerate(site.references):
                for j, t in enumerate(ref.templates):
                    patch = self.patches[name][i][j]
                    unlit = np.ascontiguousarray(dark[name][i][t.y:t.y + t.k, t.x:t.x + t.k])
                    candidates = [patch] if np.array_equal(unlit, patch) else [patch, unlit]
                    self.shared[name][i][j] = any(
                        (m := window_match(other_image, c, t.x, t.y, p.shift)) is not None
                        and m.rho > p.threshold - p.distinct_margin
                        for c in candidates for other_image in others)

    def site_score(self, image: U8Image, name: str, image_half: U8Image | None = None) -> SiteScore:
        """Site ``name``'s score in ``image``; under the strict rule a reference's last templates are
        not searched once too few could match (they show as NIL, ``why`` "skipped")."""
        p = self.params
        site = self.map.sites[name]
        best = SiteScore(name, None)
        for i, ref in enumerate(site.references):
            if p.method == "F":
                m = shifted_match(image, self.images[name][i], p.shift)
                ts = TemplateScore(m.rho, m.x, m.y, m.rho if m.rho > p.threshold else None,
                                   "" if m.rho > p.threshold else "low")
                scores = [ts]
            else:
                need = max(1, math.ceil(p.min_share * len(ref.templates) - 1e-9)) if p.rule == "strict" else 1
                scores = []
                found = 0
                for j, (patch, t) in enumerate(zip(self.patches[name][i], ref.templates)):
                    if found + len(ref.templates) - j < need:
                        scores.append(TemplateScore(0.0, 0, 0, None, "skipped"))
                        continue
                    halves = None
                    if name in self.halves and image_half is not None:
                        halves = (image_half, self.halves[name][i][j])
                    ts = replace(template_score(image, patch, t, p, halves), distinct=not self.shared[name][i][j])
                    found += ts.score is not None
                    scores.append(ts)
                if p.rule == "strict":
                    scores = consistent(scores, p.agree)
            live = [s.score for s in scores if s.score is not None]
            need = max(1, math.ceil(p.min_share * len(scores) - 1e-9)) if p.rule == "strict" else 1
            distinct = any(s.distinct for s in scores if s.score is not None) or p.rule == "paper"
            score = float(np.mean(live)) if len(live) >= need and distinct else None
            if score is not None and (best.score is None or score > best.score):
                best = SiteScore(name, score, i, tuple(scores))
            elif best.score is None and not best.templates:
                best = SiteScore(name, None, i, tuple(scores))
        return best

    def recognize(self, image: U8Image) -> Recognition:
        """The answer for a grey image of the map's size."""
        h, w = image.shape[:2]
        self.map.check_size(w, h, "the image")
        image = structure_image(image, self.params.features)
        image_half = half(image) if self.halves else None
        details = tuple(self.site_score(image, name, image_half) for name in self.map.sites)
        scores = {d.name: (None if d.score is None else round(d.score, 4)) for d in details}
        ranked = sorted((d for d in details if d.score is not None), key=lambda d: -(d.score or 0.0))
        if not ranked:
            return Recognition(None, scores, "all NIL", details)
        first = ranked[0]
        if self.params.rule == "strict" and len(ranked) > 1:
            second = ranked[1]
            if (first.score or 0.0) - (second.score or 0.0) < self.params.margin:
                return Recognition(None, scores, f"ambiguous: {first.name} {first.score:.3f}, "
                                                 f"{second.name} {second.score:.3f}", details)
        if self.params.rule == "strict" and self.params.contest and self.params.method != "F":
            for d in details:
                if d.name == first.name:
                    continue
                seen = [t.rho for t in d.templates if t.distinct and t.why in ("", "inconsistent")]
                if seen and max(seen) > (first.score or 0.0) - self.params.margin:
                    return Recognition(None, scores, f"contested: {first.name} {first.score:.3f}, a template only "
                                                     f"{d.name} has {max(seen):.3f}", details)
        return Recognition(first.name, scores, "", details)
