"""Integration test: the robot daemon's place recognition over real zenoh (a router on loopback).

The daemon runs in-process with a scripted camera fed with the sim's renders of a site where the
beacon is not in view, and a map learned from the sim's views: it publishes ``robot/{id}/site``
while the beacon is lost, answers the ``robot/{id}/site`` queryable, and learns a new site on a
``robot/{id}/site/learn?name=...`` request (stored in the map's folder).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import msgpack
import pytest
import zenoh

from robot.config import RobotConfig, SitesConfig
from robot.daemon import RobotDaemon
from robot.site_service import SiteService
from robot.sites import store
from robot.sites.learning import learn
from robot.sites.model import SitesMap
from swarm.core.camera import CameraInfo
from swarm.core.camera_feed import Frame
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.runtime import BadInput
from swarm.core.schema import decode
from swarm.core.site_messages import SiteLearned, SiteRecognition
from swarm.core.testing import SwarmProcess, free_port, open_client, wait_until
from swarm.sim.ceilings import SPOTS, SiteViews, default_site_views
from tests.integration.test_robot_daemon import RecordingMotors, ScriptedCamera

KEYS = Keys()


@pytest.fixture(scope="module")
def views() -> SiteViews:
    return default_site_views(seed=0)


Rig = tuple[RobotDaemon, ScriptedCamera, zenoh.Session, Path]


@pytest.fixture
def rig(spawn: Callable[..., SwarmProcess], views: SiteViews, tmp_path: Path) -> Iterator[Rig]:
    folder = tmp_path / "sites"
    m = SitesMap()
    for name in ("s1", "s5", "s7"):  # sites where the beacon is out of view
        m = learn(m, name, views.render(SPOTS[name], "C1"), n=3, k=64, shift=32).map
    store.save(folder, m)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    robot_session, probe = open_client(endpoint), open_client(endpoint)
    camera = ScriptedCamera()
    config = RobotConfig(id="rt", behaviour="idle", sites=SitesConfig(map=str(folder), period=0.05))
    daemon = RobotDaemon(session=robot_session, config=config, camera_info=CameraInfo.reference(), camera=camera,
                         motors=RecordingMotors(), keys=KEYS, bad_input=BadInput(logging.getLogger("test.sites")))
    try:
        daemon.start()
        yield daemon, camera, probe, folder
    finally:
        daemon.close()
        probe.close()
        robot_session.close()


def frame_at(views: SiteViews, pose: Pose2, lighting: str, seq: int) -> Frame:
    return Frame(views.render(pose, lighting, size=None), time.time_ns(), seq)  # 640x480, as the sim sends


def test_site_published_while_the_beacon_is_lost(rig: Rig, views: SiteViews) -> None:
    daemon, camera, probe, _ = rig
    got: list[SiteRecognition] = []
    lock = threading.Lock()

    def on_site(s: zenoh.Sample) -> None:
        with lock:
            got.append(decode(SiteRecognition, s.payload.to_bytes(), str(s.key_expr)))

    sub = probe.declare_subscriber(KEYS.robot_site("rt"), on_site)
    try:
        p = SPOTS["s5"]
        camera.frames.append(frame_at(views, Pose2(p.x + 0.02, p.y - 0.01, p.theta + 0.01), "C3", 1))
        daemon.step()
        assert daemon.last_reason.startswith("no beacon")  # the beacon is lost here
        deadline = time.monotonic() + 5.0
        while not got and time.monotonic() < deadline:  # the daemon's own loop, as run() would do
            daemon.step()
        wait_until(lambda: got, 2.0, "a site on robot/rt/site")
    finally:
        sub.undeclare()
    msg = got[0]
    assert msg.site == "s5" and msg.lost and msg.method == "S2" and msg.ms > 0
    assert set(msg.scores) == {"s1", "s5", "s7"} and (msg.scores["s5"] or 0) > 0.6
    assert daemon.counters["sites_published"] >= 1


def query(probe: zenoh.Session, selector: str) -> tuple[list[bytes], list[str]]:
    ok, errors = [], []
    for r in probe.get(selector, timeout=5.0):
        if r.ok is not None:
            ok.append(r.ok.payload.to_bytes())
        elif r.err is not None:
            errors.append(r.err.payload.to_string())
    return ok, errors


def test_learn_request_stores_the_current_view(rig: Rig, views: SiteViews) -> None:
    daemon, camera, probe, folder = rig
    here = Pose2(0.9, 2.5, 0.3)  # an unknown place
    camera.frames.append(frame_at(views, here, "C1", 1))
    daemon.step()
    (answer,), _ = query(probe, KEYS.robot_site("rt"))
    assert decode(SiteRecognition, answer, "q").site is None
    ok, _ = query(probe, KEYS.robot_site_learn("rt") + "?name=corner-9")
    learned = decode(SiteLearned, ok[0], "q")
    assert learned.site == "corner-9" and len(learned.templates) == 3 and learned.references == 1
    assert all(k == 64 for _, _, k in learned.templates)  # the map's 320x240, not the frame's 640x480
    assert "corner-9" in store.load(folder).sites  # on disk
    camera.frames.append(frame_at(views, Pose2(here.x + 0.02, here.y, here.theta), "C2", 2))
    daemon.step()
    ok, _ = query(probe, KEYS.robot_site("rt") + "?format=json")
    doc = json.loads(ok[0])
    assert doc["site"] == "corner-9" and set(doc["scores"]) == {"s1", "s5", "s7", "corner-9"}
    # errors come back as error replies, with the reason
    _, errors = query(probe, KEYS.robot_site_learn("rt") + "?name=corner-9")
    assert errors and "exists already" in errors[0]
    _, errors = query(probe, KEYS.robot_site_learn("rt") + "?name=bad name")
    assert errors and "invalid site name" in errors[0]
    ok, _ = query(probe, KEYS.robot_site_learn("rt") + "?name=corner-9;add=true")
    assert decode(SiteLearned, ok[0], "q").references == 2
    assert msgpack.unpackb(ok[0])["site"] == "corner-9"


def test_a_tour_recording_the_map_writes_the_leg_between_two_recognised_stops(views: SiteViews,
                                                                               tmp_path: Path) -> None:
    """SiteService.record_tour as the daemon drives it: a stop at s1, a stop at s5 (views of each,
    taken after the robot stood there), the odometry between them: the map's folder gets the edge
    s1 -> s5, a go-towards of that distance; a view before the arrival is not taken for the stop."""
    folder = tmp_path / "sites"
    m = SitesMap()
    for name in ("s1", "s5", "s7"):
        m = learn(m, name, views.render(SPOTS[name], "C1"), n=3, k=64, shift=32).map
    store.save(folder, m)
    sites = SiteService(SitesConfig(map=str(folder), record=True), camera_name="rt")
    t0 = time.time_ns()
    sites.keep(Frame(views.render(SPOTS["s7"], "C1", size=None), t0, 1))  # seen on the way, before the stop
    assert sites.record_tour([10.0], 10.0, t0 + 1000, Pose2(0.0, 0.0, 0.0)) is None  # waits for a view there
    sites.keep(Frame(views.render(SPOTS["s1"], "C2", size=None), t0 + 2000, 2))
    assert sites.record_tour([], 10.1, t0 + 3000, Pose2(0.0, 0.0, 0.0)) is None  # s1: the first stop
    sites.keep(Frame(views.render(SPOTS["s5"], "C2", size=None), t0 + 10**9, 3))
    leg = sites.record_tour([11.0], 11.0, t0 + 10**9, Pose2(1.2, 0.5, 0.3))
    assert leg is not None and (leg.src, leg.dst) == ("s1", "s5")
    edge = next(e for e in store.load(folder).edges if (e.src, e.dst) == ("s1", "s5"))
    assert edge.behaviour == "go-towards" and edge.length_m == pytest.approx(1.3, abs=1e-3)
    assert dict(edge.params)["heading_deg"] == pytest.approx(22.6, abs=0.1)
