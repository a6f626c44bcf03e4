"""``swarm sites``: place recognition from ceiling images, with a sites folder as the learned map.

    swarm sites learn SITES_DIR NAME IMAGE [--templates N] [--size K] [--force] [--add]
                      [--at X,Y ...] [--shift D] [--camera TEXT]
    swarm sites recognize SITES_DIR IMAGE [IMAGE ...] [--method F|S|S2] [--threshold T] [--shift D]
                          [--rule strict|paper] [--margin M] [--min-share S] [--features KIND]
                          [--adapt [--max-references N]]
    swarm sites list SITES_DIR
    swarm sites edge | unlink | route | map ...   the topological map (swarm.cli.sites_map)

learn: stores IMAGE (converted to grey) as site NAME's reference in SITES_DIR (created if
needed), with N templates of K x K pixels chosen automatically (or at the top-left pixels given
by --at), and prints {"site": NAME, "templates": [[x, y, K], ...]} (plus "rechosen": the other
sites whose automatic templates the new image made ambiguous and that were chosen again). An
existing NAME is an error unless --force (replace its references) or --add (one more reference).

recognize: one JSON line per image, in input order:
{"image": ..., "site": NAME or null, "scores": {site: score or null}, "ms": ...}, plus "method",
and "reason" when site is null. ms: recognition time, decoding excluded. An unreadable image or
one of another size than the map's gets a line with "error", and the command exits 1.

--adapt: a confident recognition under lighting that differs from each of the site's references
adds the image as one more reference (robot.sites.adapt), up to --max-references (4) per site;
the line then has "adapted": true and "references": the site's count.

list: one JSON line per site: {"site": NAME, "references": N, "adapted": M} (M of the N learned
by --adapt or the robot itself).

Defaults: --method S2 --threshold 0.6 --shift 32 --templates 3 --size 64, the pixel values for
320-pixel-wide images, scaled with the image's width; values given are in the image's pixels.
The decision rule (--rule strict, the default, or the paper's) is in docs/sites.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from typing import Literal

import cv2
import numpy as np

from robot.sites import store
from robot.sites.adapt import AdaptPolicy, adapt
from robot.sites.features import DEFAULT_FEATURES
from robot.sites.learning import learn
from robot.sites.model import DEFAULT_AGREE, DEFAULT_SHIFT, DEFAULT_SIZE, SitesMap, check_name, scaled_default
from robot.sites.recognition import Params, Recognizer
from swarm.cli import sites_map as topology_cli
from swarm.cli.jsonout import dumps
from swarm.core.errors import SitesError

FEATURE_KINDS = ["grey", "gradient", "local", "lograd"]  # robot.sites.features.FEATURES (not imported here: cv2)


def _xy(text: str) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a template position is X,Y (its top-left pixel), got {text!r}") from None
    return x, y


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="sites_command", metavar="SUBCOMMAND")
    sub.required = True
    learn = sub.add_parser("learn", help="store an image as a site's reference, with its templates",
                           description="Store IMAGE (grey) as site NAME's reference, templates chosen automatically.")
    learn.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map (a folder, created if needed)")
    learn.add_argument("name", metavar="NAME", help="site name, [A-Za-z0-9_-]{1,64}")
    learn.add_argument("image", metavar="IMAGE", help="the upward-camera image of the site")
    learn.add_argument("--templates", type=int, default=3, metavar="N", help="templates per reference (default: 3)")
    learn.add_argument("--size", type=int, metavar="K", help="template side in pixels (default: 64 at 320 px wide)")
    learn.add_argument("--shift", type=int, metavar="D",
                       help="search half-width the templates must be distinct within (default: 32 at 320 px wide)")
    learn.add_argument("--at", type=_xy, action="append", default=[], metavar="X,Y",
                       help="a template at this top-left pixel instead of an automatic one (repeatable)")
    mode = learn.add_mutually_exclusive_group()
    mode.add_argument("--force", action="store_true", help="replace an existing site")
    mode.add_argument("--add", action="store_true", help="add this image as another reference of an existing site")
    learn.add_argument("--camera", default="", metavar="TEXT", help="the camera, stored in the map's metadata")
    learn.set_defaults(_sites_main=_learn)
    rec = sub.add_parser("recognize", aliases=["recognise"], help="which site each image shows",
                         description="Which learned site each image shows, one JSON line per image.")
    rec.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map")
    rec.add_argument("images", nargs="+", metavar="IMAGE", help="upward-camera images")
    rec.add_argument("--method", choices=["F", "S", "S2"], default="S2",
                     help="F: whole images; S: templates over the whole image; S2 (default): templates within +-D")
    rec.add_argument("--threshold", type=float, default=0.6, metavar="T", help="NIL at or below this (default: 0.6)")
    rec.add_argument("--shift", type=int, metavar="D", help="max shift in pixels along x or y (default: 32 at 320 px)")
    rec.add_argument("--rule", choices=["strict", "paper"], default="strict",
                     help="strict (default): one displacement, 2 of 3 templates, one of them found in no other "
                          "site, a margin over the runner-up; paper: the mean of the non-NIL scores")
    rec.add_argument("--margin", type=float, default=0.05, help="strict: lead over the runner-up (default: 0.05)")
    rec.add_argument("--min-share", type=float, default=2 / 3, metavar="S",
                     help="strict: share of a reference's templates that must match (default: 2/3)")
    rec.add_argument("--features", choices=FEATURE_KINDS, default=None,
                     help="what is correlated (docs/sites.md; default: local, robot.sites.features)")
    rec.add_argument("--adapt", action="store_true",
                     help="add an image as one more reference of the site it shows when the recognition is "
                          "confident and the lighting differs from the site's references (the map is written)")
    rec.add_argument("--max-references", type=int, default=4, metavar="N",
                     help="--adapt: at most N references per site; the oldest adapted one gives way (default: 4)")
    rec.set_defaults(_sites_main=_recognize)
    show = sub.add_parser("list", help="the map's sites and how many references each holds",
                          description="One JSON line per site: its references, and how many were learned on the way.")
    show.add_argument("sites_dir", metavar="SITES_DIR", help="the sites map")
    show.set_defaults(_sites_main=_list)
    topology_cli.add_arguments(sub)  # the topological map: edge, unlink, route, map


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    args._sites_main(args, stop)


def _learn(args: argparse.Namespace, stop: threading.Event) -> None:
    check_name(args.name)
    sites_map = store.load(args.sites_dir) if store.exists(args.sites_dir) else SitesMap()
    image = store.read_grey(args.image)
    h, w = image.shape
    sites_map.check_size(w, h, args.image)
    if args.name in sites_map.sites and not (args.force or args.add):
        raise SitesError(f"site {args.name!r} exists already in {args.sites_dir}: --force to replace it, "
                         "--add for another reference")
    k = args.size if args.size is not None else scaled_default(DEFAULT_SIZE, w)
    d = args.shift if args.shift is not None else scaled_default(DEFAULT_SHIFT, w)
    if not 2 <= k <= min(w, h):
        raise SitesError(f"--size {k}: a template must be 2 to {min(w, h)} pixels for a {w}x{h} image")
    if not 1 <= args.templates <= 64:
        raise SitesError(f"--templates {args.templates}: 1 to 64 templates per reference")
    if d < 0:
        raise SitesError(f"--shift {d}: must be >= 0 pixels")
    for x, y in args.at:
        if not (0 <= x <= w - k and 0 <= y <= h - k):
            raise SitesError(f"--at {x},{y}: a {k}x{k} template must lie inside the {w}x{h} image")
    mode: Literal["new", "force", "add"] = "force" if args.force else "add" if args.add else "new"
    result = learn(sites_map, args.name, image, n=args.templates, k=k, shift=d, at=tuple(args.at), mode=mode,
                   camera=args.camera, source=args.image)
    store.save(args.sites_dir, result.map)
    line: dict[str, object] = {"site": args.name, "templates": [t.as_list() for t in result.templates]}
    if result.rechosen:
        line["rechosen"] = list(result.rechosen)
    print(dumps(line), flush=True)


def _recognize(args: argparse.Namespace, stop: threading.Event) -> None:


    sites_map = store.load(args.sites_dir)
    if sites_map.empty:
        raise SitesError(f"{args.sites_dir}: the sites map has no site; learn one first")
    features = args.features or DEFAULT_FEATURES
    d = args.shift if args.shift is not None else scaled_default(DEFAULT_SHIFT, sites_map.width)
    try:
        params = Params(method=args.method, threshold=args.threshold, shift=d, rule=args.rule,
                        margin=args.margin, min_share=args.min_share, features=features,
                        agree=scaled_default(DEFAULT_AGREE, sites_map.width))
    except ValueError as exc:
        raise SitesError(str(exc)) from None
    policy = AdaptPolicy(max_references=args.max_references) if args.adapt else None
    recognizer = Recognizer(sites_map, params)
    first = next(iter(sites_map.sites.values())).references[0].image
    recognizer.recognize(first)  # one-time costs (OpenCV's DFT set-up) stay out of `ms`
    failed: list[str] = []
    for path in args.images:
        if stop.is_set():
            break
        image = cv2.imread(path, cv2.IMREAD_GRAYSCALE) if os.path.isfile(path) else None
        problem: str | None = None
        if image is None:
            problem = f"{path}: cannot read the image"
        elif image.shape != (sites_map.height, sites_map.width):
            problem = (f"{path}: the image is {image.shape[1]}x{image.shape[0]} but the map's images are "
                       f"{sites_map.width}x{sites_map.height}")
        if problem is not None:
            failed.append(problem)
            print(dumps({"image": path, "site": None, "error": problem.split(": ", 1)[1]}), flush=True)
            continue
        grey = np.ascontiguousarray(image, dtype=np.uint8)
        start = time.perf_counter()
        result = recognizer.recognize(grey)
        ms = (time.perf_counter() - start) * 1e3
        line = {"image": path, "site": result.site, "scores": result.scores, "ms": round(ms, 3),
                "method": args.method}
        if result.site is None:
            line["reason"] = result.reason
        if policy is not None:
            learned = adapt(recognizer.map, result, grey, policy, shift=d, threshold=args.threshold,
                            source=path, features=features)
            if learned is not None and result.site is not None:
                store.save(args.sites_dir, learned.map)
                recognizer = Recognizer(learned.map, params)
                line["adapted"] = True
                line["references"] = len(learned.map.sites[result.site].references)
        print(dumps(line), flush=True)
    sys.stdout.flush()
    if failed:
        more = f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""
        raise SitesError(f"{failed[0]}{more}")


def _list(args: argparse.Namespace, stop: threading.Event) -> None:
    sites_map = store.load(args.sites_dir)
    for name, site in sites_map.sites.items():
        print(dumps({"site": name, "references": len(site.references),
                     "adapted": sum(ref.adapted for ref in site.references)}), flush=True)
