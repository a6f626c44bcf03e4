"""The demo's sites map: the simulator's eight sites learned from its own renders, as a robot would
learn them self-positioned at each (reference camera, lighting C1), and cached.

Learning chooses each site's templates by correlating candidate windows against the other sites
(seconds of a core), and ``swarm up`` (every system test too) needs the same map each time. So
the learned map is kept under the user's cache folder (``$XDG_CACHE_HOME/swarm/demo-sites``,
``~/.cache`` by default), named by a digest of what it is learned from: the rendered images, the
learning parameters and the source of ``robot.sites``. A changed renderer, seed or learning code
makes a new entry; an unwritable cache only costs the learning again.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

import robot.sites
from robot.sites import store
from robot.sites.learning import learn
from robot.sites.model import Edge, SitesMap
from swarm.sim.ceilings import SPOTS, default_site_views

LIGHTING = "C1"
N, K, SHIFT = 3, 64, 32  # templates per reference, their size and search half-width (pixels at 320x240)


def cache_root() -> Path:
    """Where the demo's learned maps are kept: ``$XDG_CACHE_HOME/swarm/demo-sites`` (``~/.cache`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "swarm" / "demo-sites"


def _digest(images: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256(repr((N, K, SHIFT, LIGHTING, RING)).encode())
    for name, image in images.items():
        h.update(name.encode() + repr(image.shape).encode() + image.tobytes())
    for source in sorted(Path(robot.sites.__file__).parent.glob("*.py")):
        h.update(source.name.encode() + source.read_bytes())
    return h.hexdigest()[:20]


RING = ("s1", "s5", "s2", "s8", "s4", "s6", "s3", "s7")  # the sites in turn around the arena's walls


def with_ring_edges(sites_map: SitesMap) -> SitesMap:
    """The demo map's edges: each site to the next around the walls and back (``RING``), each a
    go-towards: the heading to the next site from the site's learned heading, and the distance."""
    for a, b in zip(RING, RING[1:] + RING[:1]):
        for src, dst in ((a, b), (b, a)):
            p, q = SPOTS[src], SPOTS[dst]
            bearing = math.atan2(q.y - p.y, q.x - p.x) - p.theta
            heading = math.degrees(math.atan2(math.sin(bearing), math.cos(bearing)))
            distance = math.hypot(q.x - p.x, q.y - p.y)
            sites_map = sites_map.with_edge(Edge(src, dst, "go-towards", (("distance_m", round(distance, 4)),
                                                                          ("heading_deg", round(heading, 3))),
                                                 round(distance, 4), measured=0))
    return sites_map


def learn_demo_sites(folder: Path, seed: int, *, cache: Path | None = None) -> bool:
    """Write the demo's sites map (sim seed ``seed``) to ``folder``; True when it came from the cache."""
    views = default_site_views(seed)
    images = {name: views.render(pose, LIGHTING) for name, pose in SPOTS.items()}
    root = cache_root() if cache is None else cache
    entry = root / _digest(images)
    if store.exists(entry):
        with contextlib.suppress(OSError):
            shutil.copytree(entry, folder, dirs_exist_ok=True)
            return True
    sites_map = SitesMap()
    for name, pose in SPOTS.items():
        sites_map = learn(sites_map, name, images[name], n=N, k=K, shift=SHIFT, camera="sim reference",
                          source=f"sim render at {pose.x:.2f}, {pose.y:.2f}, {pose.theta:.2f}").map
        sites_map = sites_map.with_pose(name, (pose.x, pose.y, pose.theta))
    sites_map = with_ring_edges(sites_map)
    store.save(folder, sites_map)
    with contextlib.suppress(OSError):  # kept whole or not at all: another swarm up may be writing it too
        root.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=root, prefix=".new-"))
        store.save(staging, sites_map)
        try:
            staging.rename(entry)
        except OSError:
            shutil.rmtree(staging, ignore_errors=True)
    return False
