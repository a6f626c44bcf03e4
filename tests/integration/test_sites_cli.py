"""`swarm sites learn / recognize` as docs/sites.md's "Use" says: JSON lines, defaults scaled with the image's
width, the map on disk, and every error case as one line on stderr with a non-zero exit."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarm.core.geometry import Pose2
from swarm.core.testing import swarm_cli
from swarm.sim.ceilings import SPOTS, UNKNOWN, default_site_views


@pytest.fixture(scope="module")
def images(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Sim frames (320x240) of sites s1, s2, s4 under C1, queries under C2 and C4, an unknown place."""
    folder = tmp_path_factory.mktemp("views")
    views = default_site_views(seed=0)
    out: dict[str, str] = {}

    def save(name: str, image: np.ndarray) -> None:
        out[name] = str(folder / f"{name}.png")
        cv2.imwrite(out[name], image)

    for site in ("s1", "s2", "s4"):
        save(site, views.render(SPOTS[site], "C1"))
    p = SPOTS["s2"]
    save("q-s2", views.render(Pose2(p.x + 0.02, p.y - 0.01, p.theta + 0.01), "C4"))
    p = SPOTS["s4"]
    save("q-s4", views.render(Pose2(p.x - 0.01, p.y + 0.02, p.theta - 0.01), "C2"))
    save("unknown", views.render(UNKNOWN["u3"], "C1"))
    save("big", views.render(SPOTS["s1"], "C1", size=None))  # 640x480
    colour = cv2.cvtColor(views.render(SPOTS["s1"], "C1"), cv2.COLOR_GRAY2BGR)
    save("colour", colour)
    (folder / "junk.png").write_bytes(b"not an image")
    out["junk"] = str(folder / "junk.png")
    return out


def ok_json(*args: str) -> list[dict]:
    r = swarm_cli("sites", *args)
    assert r.returncode == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines()]


def one_line_error(*args: str, code: int = 1) -> str:
    r = swarm_cli("sites", *args)
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.fixture(scope="module")
def sites_dir(images: dict[str, str], tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("maps") / "hall"  # learn creates it
    for site in ("s1", "s2", "s4"):
        (line,) = ok_json("learn", str(folder), site, images[site])
        assert set(line) <= {"site", "templates", "rechosen"} and line["site"] == site
        assert len(line["templates"]) == 3 and all(k == 64 for _, _, k in line["templates"])  # 64 at 320 px
        for x, y, k in line["templates"]:
            assert 0 <= x <= 320 - k and 0 <= y <= 240 - k
    return folder


def test_learn_writes_a_documented_map(sites_dir: Path) -> None:
    index = json.loads((sites_dir / "sites.json").read_text())
    assert index["format"] == "swarm-sites" and index["version"] == 1
    assert index["image"] == {"width": 320, "height": 240}
    assert [s["name"] for s in index["sites"]] == ["s1", "s2", "s4"]
    ref = index["sites"][0]["references"][0]
    assert ref["image"] == "s1/0.png" and len(ref["templates"]) == 3 and ref["learned_at"].endswith("+00:00")
    assert cv2.imread(str(sites_dir / ref["image"]), cv2.IMREAD_UNCHANGED).shape == (240, 320)


def test_recognize_per_contract(sites_dir: Path, images: dict[str, str]) -> None:
    order = ["q-s2", "unknown", "q-s4"]
    lines = ok_json("recognize", str(sites_dir), *(images[n] for n in order))
    assert [line["image"] for line in lines] == [images[n] for n in order]
    assert [line["site"] for line in lines] == ["s2", None, "s4"]
    for line in lines:
        assert {"image", "site", "scores", "ms"} <= set(line)
        assert set(line["scores"]) == {"s1", "s2", "s4"} and line["ms"] >= 0
    assert lines[0]["scores"]["s2"] > 0.6
    assert all(v is None for v in lines[1]["scores"].values())
    for method in ("F", "S"):  # F under C2 (whole images do not survive C4, as in the paper)
        (line,) = ok_json("recognize", str(sites_dir), images["q-s4"], "--method", method)
        assert line["site"] == "s4" and line["method"] == method
    (strict_t,) = ok_json("recognize", str(sites_dir), images["q-s2"], "--threshold", "0.999")
    assert strict_t["site"] is None and strict_t["reason"] == "all NIL"


def test_force_add_and_defaults_scale_with_width(sites_dir: Path, images: dict[str, str], tmp_path: Path) -> None:
    err = one_line_error("learn", str(sites_dir), "s1", images["s1"])
    assert "exists already" in err and "--force" in err
    (line,) = ok_json("learn", str(sites_dir), "s1", images["s1"], "--force", "--templates", "2", "--size", "48")
    assert len(line["templates"]) == 2 and all(k == 48 for _, _, k in line["templates"])
    ok_json("learn", str(sites_dir), "s1", images["colour"], "--add")  # colour: converted to grey
    index = json.loads((sites_dir / "sites.json").read_text())
    assert len(index["sites"][0]["references"]) == 2
    (given,) = ok_json("learn", str(sites_dir), "s1", images["s1"], "--force", "--at", "10,20", "--at", "200,100")
    assert given["templates"] == [[10, 20, 64], [200, 100, 64]]
    (big,) = ok_json("learn", str(tmp_path / "big"), "s1", images["big"])
    assert all(k == 128 for _, _, k in big["templates"])  # 64 at 320 px -> 128 at 640 px


def test_errors_are_one_line(sites_dir: Path, images: dict[str, str], tmp_path: Path) -> None:
    assert "cannot read the image" in one_line_error("learn", str(tmp_path / "m"), "a", images["junk"])
    assert "cannot read the image" in one_line_error("learn", str(tmp_path / "m"), "a", str(tmp_path / "no.png"))
    assert "invalid site name" in one_line_error("learn", str(tmp_path / "m"), "bad name!", images["s1"])
    assert "640x480" in one_line_error("learn", str(sites_dir), "s9", images["big"])
    assert "inside the 320x240" in one_line_error("learn", str(tmp_path / "m"), "a", images["s1"], "--at", "300,0")
    assert "no site 'zz'" in one_line_error("learn", str(sites_dir), "zz", images["s1"], "--add")
    assert "not a sites map" in one_line_error("recognize", str(tmp_path / "nothing"), images["s1"])
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "sites.json").write_text(json.dumps({"format": "swarm-sites", "version": 1,
                                                  "image": {"width": 320, "height": 240}, "sites": []}))
    assert "has no site" in one_line_error("recognize", str(empty), images["s1"])
    (empty / "sites.json").write_text(json.dumps({"format": "swarm-sites", "version": 7}))
    assert "version 7" in one_line_error("recognize", str(empty), images["s1"])
    (empty / "sites.json").write_text("{")
    assert "unreadable" in one_line_error("recognize", str(empty), images["s1"])
    r = swarm_cli("sites", "recognize", str(sites_dir), images["q-s2"], images["big"], images["junk"])
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1
    assert "640x480 but the map's images are 320x240" in r.stderr and "(and 1 more)" in r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    assert [x["site"] for x in lines] == ["s2", None, None] and "error" in lines[1] and "error" in lines[2]
    assert "invalid choice" in one_line_error("recognize", str(sites_dir), images["s1"], "--method", "X", code=2)
    assert "threshold" in one_line_error("recognize", str(sites_dir), images["s1"], "--threshold", "2")


def test_adapt_learns_references_under_new_lighting_and_list_counts_them(images: dict[str, str],
                                                                          tmp_path: Path) -> None:
    """recognize --adapt: a confident answer under lighting unlike the site's references adds the
    image as a reference (written to the map); list shows each site's count; the cap holds."""
    from swarm.sim.auto_exposure import AutoExposure

    folder = tmp_path / "hall"
    for site in ("s1", "s2", "s4"):
        ok_json("learn", str(folder), site, images[site])
    views = default_site_views(seed=0)
    dusk, dim, sun = (str(tmp_path / f"{n}.png") for n in ("dusk", "dim", "sun"))
    cv2.imwrite(dusk, views.render(SPOTS["s2"], "C8", auto_exposure=AutoExposure()))
    cv2.imwrite(dim, views.render(SPOTS["s2"], "C6"))
    cv2.imwrite(sun, views.render(SPOTS["s2"], "C7", auto_exposure=AutoExposure()))
    lines = ok_json("recognize", str(folder), dusk, dusk, images["unknown"], dim, sun, "--adapt",
                    "--max-references", "3")
    assert [x["site"] for x in lines] == ["s2", "s2", None, "s2", "s2"]
    assert lines[0]["adapted"] is True and lines[0]["references"] == 2
    assert "adapted" not in lines[1] and "adapted" not in lines[2]  # the same lighting again; no site
    assert [x.get("references") for x in lines] == [2, None, None, 3, 3]  # the last one replaced dusk's
    counts = {x["site"]: (x["references"], x["adapted"]) for x in ok_json("list", str(folder))}
    assert counts["s1"] == (1, 0) and counts["s4"] == (1, 0)
    assert counts["s2"] == (3, 2)  # capped at 3, the hand-learned one kept
    index = json.loads((folder / "sites.json").read_text())
    refs = next(s for s in index["sites"] if s["name"] == "s2")["references"]
    assert [r["adapted"] for r in refs] == [False, True, True]
    assert [r["source"] for r in refs[1:]] == [dim, sun]
    assert "not a sites map" in one_line_error("list", str(tmp_path / "nothing"))


def test_edges_routes_and_the_map_picture(images: dict[str, str], tmp_path: Path) -> None:
    sites_dir = tmp_path / "map"
    for site in ("s1", "s2", "s4"):
        ok_json("learn", str(sites_dir), site, images[site])
    edge = ok_json("edge", str(sites_dir), "s1", "s2", "--behaviour", "go-towards", "--param", "heading_deg=90",
              "--param", "distance_m=2.5")
    assert edge == [{"from": "s1", "to": "s2", "behaviour": "go-towards",
                     "params": {"distance_m": 2.5, "heading_deg": 90.0}, "length_m": 2.5, "measured": 0}]
    ok_json("edge", str(sites_dir), "s2", "s4", "--behaviour", "follow-wall", "--param", "side=-1", "--param",
       "offset_m=0.4", "--param", "distance_m=3", "--length", "3.4")
    ok_json("edge", str(sites_dir), "s1", "s4", "--behaviour", "follow-corridor", "--param", "distance_m=7")
    route = ok_json("route", str(sites_dir), "s1", "s4")
    assert [(e["from"], e["to"]) for e in route] == [("s1", "s2"), ("s2", "s4")]  # 5.9 m, not 7
    lines = ok_json("map", str(sites_dir), "--png", str(tmp_path / "map.png"))
    assert {"site": "s1", "references": 1, "out": ["s2", "s4"]} in lines and len(lines) == 6
    picture = cv2.imread(str(tmp_path / "map.png"))
    assert picture is not None and picture.shape == (640, 640, 3) and (picture < 128).any()
    ok_json("unlink", str(sites_dir), "s2", "s4")
    assert [(e["from"], e["to"]) for e in ok_json("route", str(sites_dir), "s1", "s4")] == [("s1", "s4")]
    ok_json("learn", str(sites_dir), "s1", images["s1"], "--force")
    assert len(ok_json("map", str(sites_dir))) == 5  # learning a site again keeps its edges
    assert one_line_error("route", str(sites_dir), "s4", "s1") == (
        "SitesError: no route from 's4' to 's1' over the map's 2 edges")
    assert "go-towards takes heading_deg, distance_m" in one_line_error(
        "edge", str(sites_dir), "s1", "s2", "--behaviour", "go-towards", "--param", "distance_m=1")
    assert "no site 'nowhere'" in one_line_error("edge", str(sites_dir), "s1", "nowhere", "--behaviour",
                                                 "follow-corridor", "--param", "distance_m=1")
    assert "NAME=NUMBER" in one_line_error("edge", str(sites_dir), "s1", "s2", "--behaviour", "follow-corridor",
                                           "--param", "distance_m", code=2)
