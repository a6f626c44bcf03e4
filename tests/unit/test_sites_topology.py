"""robot.sites.topology and the map's edges: routes, what a robot concludes on arriving, a tour's legs,
edges validated and kept on disk. Pure, with a small synthetic map (no rendering)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robot.sites import store
from robot.sites.learning import learn
from robot.sites.model import Edge, Reference, Site, SitesMap, Template
from robot.sites.recognition import Params, Recognition, Recognizer
from robot.sites.topology import arrival, plan_route, record_leg
from swarm.core.errors import SitesError

from .test_sites import lookalikes


def go(src: str, dst: str, length: float, heading: float = 0.0) -> Edge:
    return Edge(src, dst, "go-towards", (("distance_m", length), ("heading_deg", heading)), length)


def graph(*edges: Edge, names: str = "abcdef") -> SitesMap:
    image = np.zeros((24, 32), dtype=np.uint8)
    sites = {n: Site(n, (Reference(image=image, templates=(Template(0, 0, 8),)),)) for n in names}
    m = SitesMap(32, 24, sites)
    for e in edges:
        m = m.with_edge(e)
    return m


def test_the_shortest_route_by_length_not_by_edges() -> None:
    m = graph(go("a", "b", 2), go("b", "c", 2), go("c", "d", 2), go("a", "d", 7), go("d", "e", 1))
    assert [(e.src, e.dst) for e in plan_route(m, "a", "e")] == [("a", "b"), ("b", "c"), ("c", "d"), ("d", "e")]
    assert plan_route(m, "c", "c") == ()


def test_equal_lengths_take_the_fewest_edges() -> None:
    m = graph(go("a", "b", 1), go("b", "c", 1), go("a", "c", 2))
    assert [(e.src, e.dst) for e in plan_route(m, "a", "c")] == [("a", "c")]


def test_edges_are_directed_and_a_missing_route_or_site_is_a_clear_error() -> None:
    m = graph(go("a", "b", 1))
    with pytest.raises(SitesError, match="no route from 'b' to 'a'"):
        plan_route(m, "b", "a")
    with pytest.raises(SitesError, match="no site 'z'"):
        plan_route(m, "a", "z")
    with pytest.raises(SitesError, match="no site 'z'"):
        m.with_edge(go("a", "z", 1))


@pytest.mark.parametrize("edge, message", [
    (lambda: Edge("a", "a", "go-towards", (("distance_m", 1.0), ("heading_deg", 0.0)), 1.0), "to itself"),
    (lambda: Edge("a", "b", "teleport", (), 1.0), "unknown behaviour"),
    (lambda: Edge("a", "b", "go-towards", (("distance_m", 1.0),), 1.0), "takes heading_deg, distance_m"),
    (lambda: Edge("a", "b", "follow-corridor", (("distance_m", float("nan")),), 1.0), "finite"),
    (lambda: Edge("a", "b", "follow-wall", (("side", 0.5), ("offset_m", 0.3), ("distance_m", 2.0)), 2.0), "side"),
    (lambda: Edge("a", "b", "follow-corridor", (("distance_m", 1.0),), 0.0), "length_m"),
    (lambda: Edge("a", "b c", "follow-corridor", (("distance_m", 1.0),), 1.0), "invalid site name"),
])
def test_a_bad_edge_is_refused_with_its_reason(edge: object, message: str) -> None:
    with pytest.raises(SitesError, match=message):
        edge()  # type: ignore[operator]


def test_a_leg_driven_again_refines_the_edge_length_as_the_mean_of_its_drives() -> None:
    m = graph()
    m = record_leg(m, "a", "b", "follow-corridor", {"distance_m": 4.0}, 4.2)
    m = record_leg(m, "a", "b", "follow-corridor", {"distance_m": 4.0}, 3.9)
    m = record_leg(m, "a", "b", "follow-corridor", {"distance_m": 4.0}, 4.5)
    (e,) = m.edges
    assert e.measured == 3 and e.length_m == pytest.approx(4.2)
    m = record_leg(m, "b", "a", "follow-corridor", {"distance_m": 4.0}, 4.0)
    assert len(m.edges) == 2  # the way back is an edge of its own


def recognition(site: str | None, scores: dict[str, float | None], reason: str = "") -> Recognition:
    return Recognition(site, scores, reason)


def test_arriving_the_map_settles_an_ambiguity_but_never_overrules_a_confident_answer() -> None:
    assert arrival(recognition("b", {"a": 0.7, "b": 0.9}), "b").outcome == "reached"
    tied = arrival(recognition(None, {"a": 0.81, "b": 0.79}, "ambiguous: a 0.81, b 0.79"), "b")
    assert tied.outcome == "resolved" and tied.site == "b" and tied.at_site
    wrong = arrival(recognition("a", {"a": 0.9, "b": None}), "b")
    assert wrong.outcome == "wrong-turn" and wrong.site == "a" and not wrong.at_site
    assert arrival(recognition(None, {"a": 0.81, "b": None}, "ambiguous"), "b").outcome == "unsure"
    far = arrival(recognition(None, {"a": 0.9, "b": 0.7}, "contested: a 0.9"), "b")
    assert far.outcome == "unsure" and far.site is None
    assert arrival(recognition(None, {"a": None, "b": None}, "all NIL"), "b").outcome == "unsure"


def test_a_view_the_recogniser_cannot_settle_is_settled_by_where_the_edge_leads() -> None:
    a, b, decoy = lookalikes()
    m = learn(learn(SitesMap(), "a", a, n=3, k=64, shift=32).map, "b", b, n=3, k=64, shift=32).map
    rec = Recognizer(m, Params(min_share=1 / 3))  # one template of three is enough here
    both = a.copy()
    both[190:215, 60:110] = 30  # a view with a's exit sign and b's duct: one of them, but which
    view = rec.recognize(both)
    assert view.site is None and view.scores["a"] is not None and view.scores["b"] is not None, view
    assert arrival(view, "a").site == "a" and arrival(view, "b").site == "b"
    assert rec.recognize(a).site == "a" and arrival(rec.recognize(a), "b").outcome == "wrong-turn"
    # where it cannot help: the decoy (the fixtures both share, neither's own detail) is ambiguous between
    # them even under the default rule, and is taken for where the edge leads; "resolved", never "reached"
    decoy_view = Recognizer(m, Params()).recognize(decoy)
    assert decoy_view.site is None and arrival(decoy_view, "a").outcome == "resolved"


def test_edges_are_kept_on_disk_and_a_map_without_them_still_loads(tmp_path: Path) -> None:
    a, b, _ = lookalikes()
    m = learn(learn(SitesMap(), "a", a, n=3, k=64, shift=32).map, "b", b, n=3, k=64, shift=32).map
    m = m.with_edge(Edge("a", "b", "follow-wall", (("distance_m", 3.0), ("offset_m", 0.4), ("side", -1.0)), 3.2, 2))
    store.save(tmp_path, m)
    back = store.load(tmp_path)
    assert back.edges == m.edges
    m2 = learn(back, "c", np.ascontiguousarray(np.flipud(a)), n=3, k=64, shift=32).map
    assert m2.edges == m.edges  # learning a site keeps the edges
    index = tmp_path / "sites.json"
    data = json.loads(index.read_text())
    del data["edges"]
    index.write_text(json.dumps(data))
    assert store.load(tmp_path).edges == ()
    data["edges"] = [{"from": "a", "to": "b", "behaviour": "go-towards", "params": {"distance_m": 1}, "length_m": 1}]
    index.write_text(json.dumps(data))
    with pytest.raises(SitesError, match=r"sites.json: edge a -> b: go-towards takes"):
        store.load(tmp_path)
    data["edges"] = [{"from": "a", "to": "b"}]
    index.write_text(json.dumps(data))
    with pytest.raises(SitesError, match=r"sites.json: malformed"):
        store.load(tmp_path)
