"""swarm.sim.demo_sites: the demo's sites map, learned once and then taken from the cache."""

from __future__ import annotations

from pathlib import Path

from robot.sites import store
from swarm.sim.ceilings import SPOTS
from swarm.sim.demo_sites import learn_demo_sites


def test_learned_once_then_taken_from_the_cache(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    assert learn_demo_sites(tmp_path / "a", 0, cache=cache) is False  # learned, and kept
    assert [p.name for p in cache.iterdir()] and not [p for p in cache.iterdir() if p.name.startswith(".new-")]
    assert learn_demo_sites(tmp_path / "b", 0, cache=cache) is True  # the same map, from the cache
    a, b = store.load(tmp_path / "a"), store.load(tmp_path / "b")
    assert sorted(a.sites) == sorted(b.sites) == sorted(SPOTS)
    for name in SPOTS:
        ra, rb = a.sites[name].references[0], b.sites[name].references[0]
        assert ra.templates == rb.templates and (ra.image == rb.image).all()


def test_an_unwritable_cache_only_costs_the_learning(tmp_path: Path) -> None:
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("a file where the cache folder would be")
    assert learn_demo_sites(tmp_path / "a", 0, cache=blocked) is False
    assert sorted(store.load(tmp_path / "a").sites) == sorted(SPOTS)
    assert learn_demo_sites(tmp_path / "b", 0, cache=blocked) is False  # nothing was kept: learned again
