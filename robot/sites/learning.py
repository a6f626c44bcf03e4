"""The learning phase: an image becomes a site's reference, with its templates. Pure.

Templates are chosen for distinctiveness against the map's other references, so the order in
which sites are learned would matter: a site learned early never saw the look-alike learned
after it. Learning therefore also re-chooses the automatic templates of earlier references that
the new reference now shows too (rho > T within +-D), against the whole map; templates given by
the user (``at``) are never changed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from datetime import datetime, timezone
from typing import Literal

import numpy as np

from robot.sites.correlation import U8Image, window_match
from robot.sites.features import DEFAULT_FEATURES, Features, structure_image
from robot.sites.model import Reference, SitesMap, Template
from robot.sites.templates import choose_templates
from swarm.core.errors import SitesError


@dataclass(frozen=True)
class Learned:
    map: SitesMap
    templates: tuple[Template, ...]
    rechosen: tuple[str, ...]  # other sites whose automatic templates were chosen again


def _others(sites_map: SitesMap, name: str) -> tuple[U8Image, ...]:
    return tuple(r.image for other, s in sites_map.sites.items() if other != name for r in s.references)


def learn(
    sites_map: SitesMap, name: str, image: U8Image, *, n: int, k: int, shift: int, threshold: float = 0.6,
    at: tuple[tuple[int, int], ...] = (), mode: Literal["new", "force", "add"] = "new", camera: str = "",
    source: str = "", learned_at: str | None = None, adapted: bool = False, features: Features = DEFAULT_FEATURES,
) -> Learned:
    """``sites_map`` with ``image`` (grey, the map's size) learned as site ``name``."""
    h, w = image.shape
    sites_map.check_size(w, h, source or "the image")
    if name in sites_map.sites and mode == "new":
        raise SitesError(f"site {name!r} exists already: --force to replace it, --add for another reference")
    if mode == "add" and name not in sites_map.sites:
        raise SitesError(f"--add: no site {name!r} to add a reference to")
    if at:
        templates = tuple(Template(x, y, k) for x, y in at)
    else:
        base = sites_map if mode != "force" else SitesMap(sites_map.width, sites_map.height,
                                                           {n_: s for n_, s in sites_map.sites.items() if n_ != name})
        templates = tuple(choose_templates(image, n, k, shift, others=_others(base, name), threshold=threshold,
                                           features=features))
        if not templates:
            raise SitesError(f"{source or 'the image'}: no usable template (the image has no contrast)")
    reference = Reference(image=image, templates=templates, camera=camera, source=source, auto=not at, adapted=adapted,
                          learned_at=learned_at or datetime.now(timezone.utc).isoformat(timespec="seconds"))
    out = sites_map.learned(name, reference, mode)
    rechosen = []
    compared = structure_image(image, features)
    for other, site in out.sites.items():
        if other == name:
            continue
        refs = list(site.references)
        changed = False
        for i, ref in enumerate(refs):
            if not ref.auto or not any(
                (m := window_match(compared, ref_compared[t.y:t.y + t.k, t.x:t.x + t.k], t.x, t.y, shift))
                is not None and m.rho > threshold
                for ref_compared in (np.ascontiguousarray(structure_image(ref.image, features)),)
                for t in ref.templates
            ):
                continue
            again = choose_templates(ref.image, len(ref.templates), ref.templates[0].k, shift,
                                     others=_others(out, other), threshold=threshold, features=features)
            if again:
                refs[i] = replace(ref, templates=tuple(again))
                changed = True
        if changed:
            out = replace(out, sites={**out.sites, other: replace(out.sites[other], references=tuple(refs))})
            rechosen.append(other)
    return Learned(out, templates, tuple(rechosen))
