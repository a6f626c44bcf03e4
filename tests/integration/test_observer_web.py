"""ObserverWeb in-process on a real zenoh session through a real router: the page, the MJPEG stream,
live class toggles, and stop / resume / waypoint commands received by a probe subscriber.

No browser here: HTTP through urllib, the page only checked to be served."""

from __future__ import annotations

import json
import math
import threading
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from typing import Any

import cv2
import numpy as np
import pytest
import zenoh

from observer.homography import calibrate_homography
from observer.observer import TrackReport
from observer.overlay import world_to_image, world_to_robot
from observer.web import ObserverWeb, read_mjpeg_part
from swarm.core.keys import Keys
from swarm.core.messages import Command, CommandAck, Log, Viz, VizItem
from swarm.core.runtime import msgpack_publisher
from swarm.core.schema import decode, encode
from tests.conftest import SwarmProcess, free_port, open_client, wait_until

H = calibrate_homography([[0.0, 0.0], [639.0, 0.0], [639.0, 479.0], [0.0, 479.0]],
                         [[-0.4, 2.6], [2.4, 2.5], [2.0, 0.1], [0.0, 0.0]])
POSE = (1.0, 1.2, math.pi / 2)
TIMEOUT = 5.0


def report(rid: str, x: float, y: float, theta: float | None, t: float = 100.0) -> TrackReport:
    u, v = world_to_image(H, [[x, y]])[0]
    return TrackReport(id=rid, u=float(u), v=float(v), x=x, y=y, theta=theta, identified=True, track=1, t=t,
                       vx=0.0, vy=0.0, colour="blue", expected="blue", corr=1.0, bgr=(200.0, 50.0, 50.0))


def frame() -> np.ndarray:
    img = np.full((480, 640, 3), 60, np.uint8)
    cv2.rectangle(img, (100, 100), (300, 200), (90, 90, 90), -1)
    return img


@pytest.fixture
def rig(spawn: Callable[..., SwarmProcess]) -> Iterator[tuple[ObserverWeb, zenoh.Session, Keys]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session, probe = open_client(endpoint), open_client(endpoint)
    keys = Keys("swarm")
    # port 0: the kernel picks a free port at bind and web.port reads it back (a port picked
    # beforehand by free_port() could be taken by another test before the server binds it)
    web = ObserverWeb(session=session, keys=keys, observer_id="o1", H_image_to_world=H, port=0, commands=True)
    web.start()
    assert web.port != 0 and web.url == f"http://127.0.0.1:{web.port}/"
    try:
        yield web, probe, keys
    finally:
        web.close()
        probe.close()
        session.close()


def get(web: ObserverWeb, path: str) -> bytes:
    with urllib.request.urlopen(web.url + path.lstrip("/"), timeout=TIMEOUT) as res:
        return bytes(res.read())


def post(web: ObserverWeb, path: str, body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    req = urllib.request.Request(web.url + path.lstrip("/"), data=json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=TIMEOUT) as res:
            return res.status, json.loads(res.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def read_part(stream: Any) -> bytes:
    """The JPEG of the stream's next part."""
    part = read_mjpeg_part(stream)
    assert part is not None, "the stream ended"
    return part[1]


def test_page_stream_classes_and_commands(rig: tuple[ObserverWeb, zenoh.Session, Keys]) -> None:
    web, probe, keys = rig
    reports = [report("r1", *POSE), report("r2", 0.5, 0.6, None)]

    # a robot publishes a layer, a log line; the web side stores them
    viz_pub = msgpack_publisher(probe, keys.robot_viz("r1", "plan"))
    log_pub = msgpack_publisher(probe, keys.robot_log("r1"))
    bad_pub = msgpack_publisher(probe, keys.robot_viz("r1", "junk"))
    plan = Viz(t=1, frame="robot", items=[VizItem(wkt="LINESTRING (0 0, 0.6 0.3)", style={"width": 4},
                                                  label="plan")])
    wait_until(lambda: (viz_pub.put(encode(plan)), "plan" in web.state()["classes"])[1], TIMEOUT, "the viz layer")
    wait_until(lambda: (log_pub.put(encode(Log(t=2, text="hello"))), web.cache.snapshot().logs.get("r1"))[1],
               TIMEOUT, "the log")
    wait_until(lambda: (bad_pub.put(b"\x93not a map"), web.bad.total > 0)[1], TIMEOUT, "bad input counted")

    # the page
    page = get(web, "/").decode()
    assert "<img" in page and "stream.mjpg" in page and "waypoint" in page

    # the stream: two JPEG parts, the second after a new frame
    web.on_frame(frame(), reports)
    assert web.wait_drawn()
    with urllib.request.urlopen(web.url + "stream.mjpg", timeout=TIMEOUT) as stream:
        assert stream.headers["Content-Type"].startswith("multipart/x-mixed-replace")
        first = read_part(stream)
        web.on_frame(frame(), reports)
        assert web.wait_drawn()
        second = read_part(stream)
    for jpeg in (first, second):
        img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        assert img is not None and img.shape == (480, 640, 3)

    # state
    state = json.loads(get(web, "/state.json"))
    assert [r["id"] for r in state["robots"]] == ["r1", "r2"]
    assert state["robots"][0]["log"][-1]["text"] == "hello"
    assert state["classes"]["plan"]["visible"] is True and (state["width"], state["height"]) == (640, 480)

    # toggling the class changes the next frame
    web.on_frame(frame(), reports)
    assert web.wait_drawn()
    shown = get(web, "/frame.jpg")
    status, doc = post(web, "/classes", {"layer": "plan", "visible": False})
    assert status == 200 and doc["visible"] is False
    web.on_frame(frame(), reports)
    assert web.wait_drawn()
    hidden = get(web, "/frame.jpg")
    assert hidden != shown
    assert json.loads(get(web, "/state.json"))["classes"]["plan"]["visible"] is False
    assert post(web, "/classes", {"layer": "plan", "alpha": 3})[0] == 400

    # commands: a probe subscriber on r1's cmd key receives them
    got: list[Command] = []
    lock = threading.Lock()

    def on_cmd(sample: zenoh.Sample) -> None:  # r1 as a robot: it acknowledges what it gets
        cmd = decode(Command, sample.payload.to_bytes(), str(sample.key_expr))
        with lock:
            got.append(cmd)
        probe.put(keys.robot_ack("r1"), encode(CommandAck(t=1, id=cmd.id or "", kind=cmd.kind)))

    sub = probe.declare_subscriber(keys.robot_cmd("r1"), on_cmd)
    try:
        # the subscription reaches the router asynchronously: resend until one arrives
        wait_until(lambda: post(web, "/command", {"id": "r1", "kind": "stop"})[1]["ok"] and got, TIMEOUT,
                   "a stop command")
        assert got[0].kind == "stop"
        status, doc = post(web, "/command", {"id": "r1", "kind": "resume"})
        assert status == 200 and doc["ok"] and (doc["id"], doc["kind"]) == ("r1", "resume")
        assert doc["ack"] == next(c.id for c in reversed(got) if c.kind == "resume")  # the robot's own answer
        wait_until(lambda: any(c.kind == "resume" for c in got), TIMEOUT, "a resume command")

        # waypoint: drag to the pixel of world (0.5, 1.7); r1 at (1.0, 1.2) facing +y
        target = (0.5, 1.7)
        u, v = world_to_image(H, [target])[0]
        status, ack = post(web, "/waypoint", {"id": "r1", "u": float(u), "v": float(v)})
        assert status == 200 and ack["ok"] and ack["frame"] == "robot"
        expected = world_to_robot([target], POSE)[0]  # forward 0.5, left 0.5
        assert np.allclose(expected, [0.5, 0.5])
        assert abs(ack["x"] - expected[0]) < 1e-6 and abs(ack["y"] - expected[1]) < 1e-6
        wp = wait_until(lambda: next((c for c in got if c.kind == "waypoint"), None), TIMEOUT, "a waypoint")
        assert wp is not None and wp.frame == "robot" and wp.x is not None and wp.y is not None
        assert abs(wp.x - expected[0]) < 1e-6 and abs(wp.y - expected[1]) < 1e-6
        assert wp.t == int(100.0 * 1e9)  # the capture time of the pose it is relative to
    finally:
        sub.undeclare()
    # no robot answers: the page says so (504) instead of ok
    status, doc = post(web, "/command", {"id": "r7", "kind": "stop"})
    assert status == 504 and "not acknowledged in 1 s" in doc["error"]

    # refusals: a bad body is a 400 counted as bad input; a robot not ready (409) or a wrong path is not
    before = web.bad.total
    assert post(web, "/waypoint", {"id": "r2", "u": 10.0, "v": 10.0})[0] == 409  # no heading yet
    assert post(web, "/waypoint", {"id": "r9", "u": 10.0, "v": 10.0})[0] == 409  # not tracked
    status, doc = post(web, "/command", {"id": "r1", "kind": "dance"})
    assert status == 400 and doc == {"ok": False, "error": "kind must be stop or resume, got 'dance'"}
    assert post(web, "/command", {"id": "../x", "kind": "stop"})[0] == 400
    assert post(web, "/nowhere", {})[0] == 404
    assert web.bad.total == before + 2 and web.bad.snapshot()["http /command"] == 2


def read_part_headers(stream: Any) -> tuple[dict[str, str], bytes]:
    """One part of the multipart stream with its headers (lower-case names)."""
    part = read_mjpeg_part(stream)
    assert part is not None, "the stream ended"
    return part


def test_calibrate_from_clicked_points_is_used_and_saved(spawn: Callable[..., SwarmProcess],
                                                         tmp_path: Any) -> None:
    """POST /calibrate with clicked pixels and typed world points: the new H is served, handed to
    the tracker's setter and saved (the previous file kept); /adjust moves the origin; bad point
    sets are refused with a 400 and counted."""
    from observer.homography import apply_homography, load_homography, save_homography

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    path = tmp_path / "H.yaml"
    save_homography(path, H)
    handed: list[np.ndarray] = []
    web = ObserverWeb(session=session, keys=Keys("swarm"), observer_id="o1", H_image_to_world=H, port=0, commands=True,
                      homography_file=str(path), on_homography=handed.append)
    web.start()
    try:
        # the true world is the old one shifted by (+1, -0.5) m: click 5 pixels, type their true positions
        rng = np.random.default_rng(3)
        pixels = rng.uniform([40, 40], [600, 440], size=(5, 2))
        truth = apply_homography(H, pixels) + np.array([1.0, -0.5])
        points = [{"u": float(u), "v": float(v), "x": float(x), "y": float(y)}
                  for (u, v), (x, y) in zip(pixels, truth)]
        status, doc = post(web, "/calibrate", {"points": points})
        assert status == 200 and doc["ok"] and doc["points"] == 5, doc
        assert doc["rms_m"] < 1e-6 and doc["rms_px"] < 1e-4 and doc["saved"] == str(path)
        new_H = np.array(doc["H"])
        probe_px = np.array([[320.0, 240.0]])
        assert np.allclose(apply_homography(new_H, probe_px), apply_homography(H, probe_px) + np.array([1.0, -0.5]),
                           atol=1e-6)
        assert len(handed) == 1 and np.allclose(handed[0], new_H)
        assert np.allclose(load_homography(path), new_H)
        assert np.allclose(load_homography(str(path) + ".bak"), H)
        assert np.allclose(json.loads(get(web, "/state.json"))["H"], new_H)

        # a waypoint now goes through the new H: r1 tracked at world (1, 1.2) facing +y (new frame)
        u, v = world_to_image(new_H, [[1.0, 1.2]])[0]
        tu, tv = world_to_image(new_H, [[1.0, 1.7]])[0]
        web.on_frame(frame(), [TrackReport(id="r1", u=float(u), v=float(v), x=1.0, y=1.2, theta=math.pi / 2,
                                           identified=True, track=1, t=1.0, vx=0.0, vy=0.0, colour="blue",
                                           expected="blue", corr=1.0, bgr=(200.0, 50.0, 50.0))])
        assert web.wait_drawn()
        robot = open_client(endpoint)  # r1 answers the waypoint
        answer = robot.declare_subscriber(Keys("swarm").robot_cmd("r1"), lambda smp: robot.put(
            Keys("swarm").robot_ack("r1"), encode(CommandAck(t=1, id=decode(
                Command, smp.payload.to_bytes(), str(smp.key_expr)).id or "", kind="waypoint"))))
        try:
            status, ack = wait_until(lambda: (lambda r: r if r[0] == 200 else None)(
                post(web, "/waypoint", {"id": "r1", "u": float(tu), "v": float(tv)})), TIMEOUT, "an answered waypoint")
        finally:
            answer.undeclare()
            robot.close()
        assert status == 200 and abs(ack["x"] - 0.5) < 1e-6 and abs(ack["y"]) < 1e-6

        # origin and +x from a click and a drag
        o_px = world_to_image(new_H, [[2.0, 1.0]])[0]
        d_px = world_to_image(new_H, [[2.0, 2.0]])[0]  # +y of the old frame becomes +x
        status, doc = post(web, "/adjust", {"origin": {"u": float(o_px[0]), "v": float(o_px[1])},
                                            "direction": {"u": float(d_px[0]), "v": float(d_px[1])}})
        assert status == 200 and doc["ok"]
        moved = apply_homography(np.array(doc["H"]), world_to_image(new_H, [[2.0, 1.5]]))[0]
        assert np.allclose(moved, [0.5, 0.0], atol=1e-6)
        assert len(handed) == 2

        # refusals: too few points, points on a line, not numbers, a bad origin; counted, H unchanged
        before = web.bad.total
        three = points[:3]
        line = [{"u": 10.0 * i, "v": 10.0 * i, "x": 0.1 * i, "y": 0.2 * i} for i in range(5)]
        nan = [dict(p, x="nan") for p in points]
        for body in ({"points": three}, {"points": line}, {"points": nan}, {"points": "all"},
                     {"origin": [1, 2]}):
            target = "/adjust" if "origin" in body else "/calibrate"
            status, doc = post(web, target, body)
            assert status == 400 and not doc["ok"] and doc["error"], (body, doc)
        assert web.bad.total == before + 5
        assert len(handed) == 2 and np.allclose(load_homography(path), np.array(json.loads(
            get(web, "/state.json"))["H"]))
    finally:
        web.close()
        session.close()


def test_stream_parts_carry_the_frame_capture_time(rig: tuple[ObserverWeb, zenoh.Session, Keys]) -> None:
    web, _, _ = rig
    web.on_frame(frame(), [], t_ns=123_456_789)
    assert web.wait_drawn()
    with urllib.request.urlopen(web.url + "stream.mjpg", timeout=TIMEOUT) as stream:
        headers, jpeg = read_part_headers(stream)
        assert headers["x-frame-time"] == "123456789" and jpeg[:2] == b"\xff\xd8"
        web.on_frame(frame(), [], t_ns=987_654_321)
        assert web.wait_drawn()
        headers, _ = read_part_headers(stream)
        assert headers["x-frame-time"] == "987654321"


def test_a_page_without_commands_only_shows(spawn: Callable[..., SwarmProcess]) -> None:
    """Without --http-commands the page's commands and calibrations do not exist (404), nothing is
    published on a robot's cmd key, and the state says so."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session, probe = open_client(endpoint), open_client(endpoint)
    keys = Keys("swarm")
    got: list[bytes] = []
    sub = probe.declare_subscriber(keys.robot_cmd("r1"), lambda s: got.append(s.payload.to_bytes()))
    web = ObserverWeb(session=session, keys=keys, observer_id="o1", H_image_to_world=H, port=0)
    web.start()
    try:
        web.on_frame(frame(), [report("r1", *POSE)])
        assert web.wait_drawn()
        for path, body in (("/command", {"id": "r1", "kind": "stop"}), ("/waypoint", {"id": "r1", "u": 1, "v": 2}),
                           ("/adjust", {"origin": {"u": 1, "v": 2}})):
            status, doc = post(web, path, body)
            assert status == 404 and "--http-commands" in doc["error"], (path, doc)
        assert json.loads(get(web, "/state.json"))["commands"] is False
        assert web.counters["commands"] == 0 and not got
    finally:
        web.close()
        sub.undeclare()
        probe.close()
        session.close()
