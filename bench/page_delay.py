"""Benchmark of the observer page's end-to-end video delay, beside the raw camera feed's delay.

Starts its own ``swarm up`` with the page on a free port (or measures a running one with
``--connect`` and ``--http``), then for ``--seconds`` at the same time:

- reads the page's MJPEG stream (``/stream.mjpg``) as a browser does; each part carries
  ``X-Frame-Time``, the capture time of the overhead frame it was drawn on, so the delay of a part
  is its arrival here (after its last byte) minus that capture time: simulator render, zenoh,
  tracking, overlay, JPEG encoding and HTTP together;
- subscribes to the overhead camera's own frames (``sim/overhead/{observer}``) through the same
  router: the raw feed's delay from capture to arrival here, the baseline measured in the same run.

It prints the median and p95 of both, their ratio, the stream's frame rate beside the camera's,
and the p95 gap between parts (smoothness). A browser adds its JPEG decode and paint (a few ms)
on top; that is not measured here.

    .venv/bin/python bench/page_delay.py --seconds 15 [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench.spine import pct
from observer.web import read_mjpeg_part
from swarm.core.keys import Keys
from swarm.core.sim_messages import CameraFrame
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, open_client, page_request, wait_until


def read_parts(url: str, token: Path, until: float, out: list[tuple[int, int]], stop: threading.Event) -> None:
    """(capture ns, arrival ns) of every part of the MJPEG stream until ``until`` (monotonic)."""
    with urllib.request.urlopen(page_request(url, token), timeout=10) as stream:
        while time.monotonic() < until and not stop.is_set():
            part = read_mjpeg_part(stream)
            if part is None:
                return
            out.append((int(part[0]["x-frame-time"]), time.time_ns()))


def page_up(base: str, token: Path) -> bool:
    """The observer page serves frames and robots."""
    try:
        with urllib.request.urlopen(page_request(base + "/state.json", token), timeout=2) as r:
            doc = json.loads(r.read())
    except OSError:
        return False
    return bool(doc.get("frames", 0) > 0 and len(doc.get("robots", [])) > 0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--observer", default="o1", help="the observer whose page and camera are measured")
    ap.add_argument("--connect", help="measure a running swarm at this zenoh endpoint (with --http)")
    ap.add_argument("--http", help="HOST:PORT of the running observer's page (with --connect)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    if (args.connect is None) != (args.http is None):
        ap.error("--connect and --http go together (measure a running swarm) or not at all")
    keys = Keys()
    up = None
    endpoint, http = args.connect, args.http
    if endpoint is None:
        endpoint, http = f"tcp/127.0.0.1:{free_port()}", f"127.0.0.1:{free_port()}"
        logs = Path(tempfile.mkdtemp(prefix="bench-page-"))
        up = SwarmProcess(["up", "--listen", endpoint, "--http", http, "--quiet", "--robots", str(args.robots),
                           "--log-dir", str(logs)], logs / "up.log", new_session=True)
    base = f"http://{http}"
    parts: list[tuple[int, int]] = []
    session = open_client(endpoint, timeout=15.0)
    stop = threading.Event()
    try:
        token = logs / "page.token"  # swarm up's page commands robots, so it has a login: the bench is a script
        wait_until(lambda: page_up(base, token), 60.0, "the observer page", interval=0.2)
        with SampleRecorder(session, keys.sim_overhead(args.observer), CameraFrame, keys=keys) as frames:
            until = time.monotonic() + args.seconds
            reader = threading.Thread(target=read_parts, args=(base + "/stream.mjpg", token, until, parts, stop),
                                      daemon=True)
            reader.start()
            reader.join(args.seconds + 15)
            stop.set()
        raw = [(r.value.t, r.received_ns) for r in frames.snapshot()]
    finally:
        session.close()
        if up is not None:
            up.stop(timeout=15.0)
    figures = summarise(raw, parts)
    f = figures
    print(f"observer page delay: {f['parts']} MJPEG parts and {f['camera_frames']} camera frames in "
          f"{args.seconds:.0f} s, {args.robots} robots")
    print(f"  page (capture -> MJPEG part received)  median {f['page_ms_median']:.1f} ms, "
          f"p95 {f['page_ms_p95']:.1f} ms")
    print(f"  baseline, same run: raw camera frame over zenoh  median {f['raw_ms_median']:.1f} ms, "
          f"p95 {f['raw_ms_p95']:.1f} ms")
    print(f"  ratio page / raw (medians) {f['ratio']:.1f}x; page adds {f['added_ms_median']:.1f} ms")
    print(f"  rate: stream {f['stream_fps']:.1f} fps, camera {f['camera_fps']:.1f} fps "
          f"({100 * f['rate_share']:.0f} % of frames reach the page); gap between parts p95 "
          f"{f['gap_ms_p95']:.0f} ms")
    if args.json:
        print(json.dumps(figures))
    return 0


def summarise(raw: list[tuple[int, int]], parts: list[tuple[int, int]]) -> dict[str, Any]:
    parts = parts[1:]  # the first part is whatever frame was latest at connect time (the page draws while watched)
    page = [(arr - cap) * 1e-6 for cap, arr in parts]
    cam = [(arr - cap) * 1e-6 for cap, arr in raw]
    gaps = np.diff([arr for _, arr in parts]) * 1e-6 if len(parts) > 1 else np.array([])
    span = lambda xs: (xs[-1][0] - xs[0][0]) * 1e-9 if len(xs) > 1 else float("nan")  # noqa: E731
    stream_fps = (len(parts) - 1) / span(parts) if len(parts) > 1 else float("nan")
    camera_fps = (len(raw) - 1) / span(raw) if len(raw) > 1 else float("nan")
    out = {
        "parts": len(parts), "camera_frames": len(raw),
        "page_ms_median": pct(page, 50), "page_ms_p95": pct(page, 95),
        "raw_ms_median": pct(cam, 50), "raw_ms_p95": pct(cam, 95),
        "stream_fps": stream_fps, "camera_fps": camera_fps,
        "gap_ms_p95": float(np.percentile(gaps, 95)) if len(gaps) else float("nan"),
    }
    out["ratio"] = out["page_ms_median"] / out["raw_ms_median"]
    out["added_ms_median"] = out["page_ms_median"] - out["raw_ms_median"]
    out["rate_share"] = stream_fps / camera_fps
    return out


if __name__ == "__main__":
    sys.exit(main())
