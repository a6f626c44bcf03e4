"""The sites map on disk: a folder with ``sites.json`` and one PNG per reference (docs/sites.md).

    SITES_DIR/sites.json          {"format": "swarm-sites", "version": 1,
                                   "image": {"width": W, "height": H},
                                   "sites": [{"name": N, "references": [
                                       {"image": "N/0.png", "templates": [[x, y, K], ...],
                                        "learned_at": ISO-8601 UTC, "camera": ..., "source": ...,
                                        "auto": true, "adapted": false}],
                                    "pose": [x, y, theta]}],        (optional: where it was learned, in G)
                                   "edges": [{"from": A, "to": B, "behaviour": "go-towards",
                                              "params": {"heading_deg": 90, "distance_m": 3.0},
                                              "length_m": 3.0, "measured": 1}]}
    SITES_DIR/N/0.png, 1.png ...  grey 8-bit references (lossless), W x H

Templates are the K x K sub-images of their reference at (x, y) (top-left pixel), so the PNG is
the one copy of the pixels. Writing is atomic per file (a temporary file, then rename), and
``sites.json`` is written last, so a map is never half-updated.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from robot.sites.model import NAME_RE, Edge, Reference, Site, SitesMap, Template
from swarm.core.errors import SitesError

FORMAT = "swarm-sites"
VERSION = 1
INDEX = "sites.json"


def read_grey(path: str | Path) -> np.ndarray:
    """A grey uint8 image from any file OpenCV reads (colour converted to grey); SitesError if unreadable."""
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if Path(path).is_file() else None
    if image is None:
        raise SitesError(f"{path}: cannot read the image (missing, or not an image format OpenCV reads)")
    out: np.ndarray = np.ascontiguousarray(image, dtype=np.uint8)
    return out


def exists(folder: str | Path) -> bool:
    return (Path(folder) / INDEX).is_file()


def load(folder: str | Path) -> SitesMap:
    """Read a sites map; SitesError naming the file and the problem when it cannot be used."""
    root = Path(folder)
    index = root / INDEX
    if not index.is_file():
        what = "does not exist" if not root.exists() else f"has no {INDEX}"
        raise SitesError(f"{root}: not a sites map ({what}); `swarm sites learn {root} NAME IMAGE` makes one")
    try:
        data = json.loads(index.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SitesError(f"{index}: unreadable ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise SitesError(f"{index}: not a sites map (expected \"format\": \"{FORMAT}\")")
    if data.get("version") != VERSION:
        raise SitesError(f"{index}: sites map version {data.get('version')!r}, this build reads version {VERSION}")
    try:
        width, height = int(data["image"]["width"]), int(data["image"]["height"])
        sites: dict[str, Site] = {}
        for entry in data["sites"]:
            name = str(entry["name"])
            if not NAME_RE.fullmatch(name) or name in sites:
                raise SitesError(f"{index}: invalid or repeated site name {name!r}")
            refs = []
            for r in entry["references"]:
                image_path = root / str(r["image"])
                image = read_grey(image_path)
                if image.shape != (height, width):
                    raise SitesError(f"{image_path}: is {image.shape[1]}x{image.shape[0]}, the map says "
                                     f"{width}x{height}")
                templates = tuple(Template(int(x), int(y), int(k)) for x, y, k in r["templates"])
                refs.append(Reference(image=image, templates=templates, learned_at=str(r.get("learned_at", "")),
                                      camera=str(r.get("camera", "")), source=str(r.get("source", "")),
                                      auto=bool(r.get("auto", True)), adapted=bool(r.get("adapted", False))))
            if not refs:
                raise SitesError(f"{index}: site {name!r} has no reference")
            pose = entry.get("pose")  # where the site was learned, in G (absent: not known)
            if pose is not None and not (isinstance(pose, list) and len(pose) == 3):
                raise SitesError(f"{index}: site {name!r}: pose is [x, y, theta], got {pose!r}")
            sites[name] = Site(name, tuple(refs))
        out = SitesMap(width=width, height=height, sites=sites)
        for entry in data["sites"]:
            if entry.get("pose") is not None:
                try:
                    x, y, theta = (float(v) for v in entry["pose"])
                    out = out.with_pose(str(entry["name"]), (x, y, theta))
                except SitesError as exc:
                    raise SitesError(f"{index}: {exc}") from None
        for e in data.get("edges", []):  # absent in maps written before the topological map
            out = _with_edge(index, out, e)
    except (KeyError, TypeError, ValueError) as exc:
        raise SitesError(f"{index}: malformed ({type(exc).__name__}: {exc})") from None
    return out


def _with_edge(index: Path, sites_map: SitesMap, entry: Any) -> SitesMap:
    """``sites_map`` with the edge of one ``edges`` entry of ``index``; SitesError naming the file."""
    params = entry["params"]
    if not isinstance(params, dict):
        raise SitesError(f"{index}: an edge's params must be an object, got {params!r}")
    try:
        edge = Edge(src=str(entry["from"]), dst=str(entry["to"]), behaviour=str(entry["behaviour"]),
                    params=tuple((str(k), float(v)) for k, v in params.items()), length_m=float(entry["length_m"]),
                    measured=int(entry.get("measured", 1)))
        if any((x.src, x.dst) == (edge.src, edge.dst) for x in sites_map.edges):
            raise SitesError(f"two edges {edge.src} -> {edge.dst}")
        return sites_map.with_edge(edge)
    except SitesError as exc:
        raise SitesError(f"{index}: {exc}") from None


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save(folder: str | Path, sites_map: SitesMap) -> None:
    """Write ``sites_map`` to ``folder`` (created if needed), replacing what was there."""
    root = Path(folder)
    try:
        root.mkdir(parents=True, exist_ok=True)
        entries: list[dict[str, Any]] = []
        for name, site in sites_map.sites.items():
            refs = []
            for i, ref in enumerate(site.references):
                rel = f"{name}/{i}.png"
                ok, png = cv2.imencode(".png", ref.image)
                if not ok:
                    raise SitesError(f"{root / rel}: PNG encoding failed")
                _write_atomic(root / rel, png.tobytes())
                refs.append({"image": rel, "templates": [t.as_list() for t in ref.templates],
                             "learned_at": ref.learned_at, "camera": ref.camera, "source": ref.source,
                             "auto": ref.auto, "adapted": ref.adapted})
            for stale in sorted((root / name).glob("*.png")):  # references a --force replaced
                if stale.stem.isdigit() and int(stale.stem) >= len(site.references):
                    stale.unlink()
            entry: dict[str, Any] = {"name": name, "references": refs}
            if site.pose is not None:
                entry["pose"] = list(site.pose)
            entries.append(entry)
        edges = [{"from": e.src, "to": e.dst, "behaviour": e.behaviour, "params": e.param, "length_m": e.length_m,
                  "measured": e.measured}
                 for e in sites_map.edges]
        index = {"format": FORMAT, "version": VERSION,
                 "image": {"width": sites_map.width, "height": sites_map.height}, "sites": entries, "edges": edges}
        _write_atomic(root / INDEX, (json.dumps(index, indent=1) + "\n").encode())
    except OSError as exc:
        raise SitesError(f"{root}: cannot write the sites map ({exc.strerror or exc})") from None
