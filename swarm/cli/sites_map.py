"""``swarm sites`` subcommands of the topological map: its edges, routes over them, and a picture.

    swarm sites edge SITES_DIR FROM TO --behaviour B --param NAME=VALUE ... [--length M]
    swarm sites unlink SITES_DIR FROM TO
    swarm sites route SITES_DIR FROM TO
    swarm sites map SITES_DIR [--png FILE]

edge: adds (or replaces) the directed edge FROM -> TO: the behaviour that takes a robot from
FROM's learned pose to TO (go-towards: heading_deg, distance_m; follow-wall: side (+1 the wall
on the left, -1 on the right), offset_m, distance_m; follow-corridor: distance_m), and its
length (default: distance_m), by which routes are planned. Prints the edge as one JSON line.
The way back is an edge of its own.

route: the shortest route, one JSON line per edge in driving order; exits 1 when there is none.

map: one JSON line per site ({"site", "references", "out": [sites its edges lead to]}) and per
edge; --png draws the graph (sites on a circle, arrows labelled with their lengths).
"""

from __future__ import annotations

import argparse
import math
import threading
from pathlib import Path

import cv2
import numpy as np

from robot.sites import store
from robot.sites.model import BEHAVIOURS, Edge, SitesMap
from robot.sites.topology import plan_route
from swarm.cli.jsonout import dumps
from swarm.core.errors import SitesError


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not sep or not name or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"a parameter is NAME=NUMBER, got {text!r}")
    return name, number


def add_arguments(sub: argparse._SubParsersAction) -> None:
    edge = sub.add_parser("edge", help="add or replace the edge FROM -> TO of the topological map",
                          description="Add (or replace) the directed edge FROM -> TO: the behaviour that takes a "
                                      "robot from FROM's learned pose to TO, and its length.")
    edge.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map")
    edge.add_argument("src", metavar="FROM", help="the site the edge starts at")
    edge.add_argument("dst", metavar="TO", help="the site it leads to")
    edge.add_argument("--behaviour", required=True, choices=sorted(BEHAVIOURS),
                      help="go-towards (heading_deg, distance_m), follow-wall (side, offset_m, distance_m), "
                           "follow-corridor (distance_m)")
    edge.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                      help="one of the behaviour's parameters (repeat for each)")
    edge.add_argument("--length", type=float, metavar="M", help="the edge's length, m (default: distance_m)")
    edge.set_defaults(_sites_main=_edge)
    unlink = sub.add_parser("unlink", help="remove the edge FROM -> TO", description="Remove the edge FROM -> TO.")
    unlink.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map")
    unlink.add_argument("src", metavar="FROM")
    unlink.add_argument("dst", metavar="TO")
    unlink.set_defaults(_sites_main=_unlink)
    route = sub.add_parser("route", help="the shortest route from one site to another",
                           description="The shortest route FROM -> TO over the map's edges, one JSON line per edge.")
    route.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map")
    route.add_argument("src", metavar="FROM")
    route.add_argument("dst", metavar="TO")
    route.set_defaults(_sites_main=_route)
    graph = sub.add_parser("map", help="the topological map: sites and edges (and a picture)",
                           description="One JSON line per site and per edge; --png draws the graph.")
    graph.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map")
    graph.add_argument("--png", metavar="FILE", help="draw the graph to this PNG file")
    graph.set_defaults(_sites_main=_map)


def edge_line(e: Edge) -> dict[str, object]:
    return {"from": e.src, "to": e.dst, "behaviour": e.behaviour, "params": e.param, "length_m": round(e.length_m, 4),
            "measured": e.measured}


def _edge(args: argparse.Namespace, stop: threading.Event) -> None:
    sites_map = store.load(args.sites_dir)
    params = dict(args.param)
    if len(params) != len(args.param):
        raise SitesError("--param: a parameter given twice")
    length = args.length if args.length is not None else params.get("distance_m")
    if length is None:
        raise SitesError("--length: the edge's length is needed when the behaviour has no distance_m")
    edge = Edge(src=args.src, dst=args.dst, behaviour=args.behaviour, params=tuple(sorted(params.items())),
                length_m=float(length), measured=0)
    store.save(args.sites_dir, sites_map.with_edge(edge))
    print(dumps(edge_line(edge)), flush=True)


def _unlink(args: argparse.Namespace, stop: threading.Event) -> None:
    sites_map = store.load(args.sites_dir)
    store.save(args.sites_dir, sites_map.without_edge(args.src, args.dst))
    print(dumps({"removed": {"from": args.src, "to": args.dst}}), flush=True)


def _route(args: argparse.Namespace, stop: threading.Event) -> None:
    for e in plan_route(store.load(args.sites_dir), args.src, args.dst):
        print(dumps(edge_line(e)), flush=True)


def _map(args: argparse.Namespace, stop: threading.Event) -> None:
    sites_map = store.load(args.sites_dir)
    for name, site in sites_map.sites.items():
        print(dumps({"site": name, "references": len(site.references),
                     "out": [e.dst for e in sites_map.edges if e.src == name]}), flush=True)
    for e in sites_map.edges:
        print(dumps(edge_line(e)), flush=True)
    if args.png:
        ok, png = cv2.imencode(".png", draw_map(sites_map))
        if not ok:
            raise SitesError(f"{args.png}: PNG encoding failed")
        try:
            Path(args.png).write_bytes(png.tobytes())
        except OSError as exc:
            raise SitesError(f"{args.png}: cannot write the picture ({exc.strerror or exc})") from None


def draw_map(sites_map: SitesMap, size: int = 640) -> np.ndarray:
    """The graph as a picture: sites on a circle in the order learned, each edge an arrow labelled
    with its length (m); a pair of opposite edges drawn side by side."""
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    names = list(sites_map.sites)
    n = max(len(names), 1)
    c, r = size / 2.0, size * 0.36
    angle = [2 * math.pi * i / n - math.pi / 2 for i in range(len(names))]  # the first site at the top
    at = {name: (c + r * math.cos(a), c + r * math.sin(a)) for name, a in zip(names, angle)}
    for e in sites_map.edges:
        (x0, y0), (x1, y1) = at[e.src], at[e.dst]
        d = math.hypot(x1 - x0, y1 - y0) or 1.0
        ux, uy = (x1 - x0) / d, (y1 - y0) / d
        ox, oy = -uy * 6, ux * 6  # to the right of the direction of travel: the way back beside it
        a = (round(x0 + ux * 24 + ox), round(y0 + uy * 24 + oy))
        b = (round(x1 - ux * 24 + ox), round(y1 - uy * 24 + oy))
        cv2.arrowedLine(img, a, b, (160, 90, 40), 1, cv2.LINE_AA, tipLength=12 / d)
        mid = (round((a[0] + b[0]) / 2 + ox * 2), round((a[1] + b[1]) / 2 + oy * 2))
        cv2.putText(img, f"{e.length_m:.1f}", mid, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (160, 90, 40), 1, cv2.LINE_AA)
    for name, (x, y) in at.items():
        cv2.circle(img, (round(x), round(y)), 20, (40, 40, 40), 1, cv2.LINE_AA)
        (w, _), _ = cv2.getTextSize(name, cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)
        cv2.putText(img, name, (round(x - w / 2), round(y + 36)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return img
