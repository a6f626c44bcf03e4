"""The observer's page in a real headless browser (Debian's chromium, driven by Playwright) against a
running `swarm up`: the video updates, a class toggle changes the picture, a click stops a robot (its
sim truth stops moving), a drag sends a waypoint it drives to (sim truth within 5 cm)."""

from __future__ import annotations

import json
import math
import os
import shutil
import threading
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import zenoh

from observer.homography import load_homography
from observer.image_plane import ImagePlane
from swarm.core.camera import load_camera_info
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.schema import decode
from swarm.core.sim_messages import Truth
from swarm.core.testing import page_request
from tests.conftest import SwarmProcess, free_port, open_client, swarm_cli, wait_until

pytestmark = pytest.mark.system
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]
KEYS = Keys()

if CHROMIUM is None:
    if os.environ.get("CI"):
        raise RuntimeError("chromium is not installed: .ci/run installs Debian's chromium")
    pytest.skip("chromium is not installed (make test installs it where it can)", allow_module_level=True)


@pytest.fixture(scope="module")
def swarm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("page")
    endpoint, http = f"tcp/127.0.0.1:{free_port()}", f"127.0.0.1:{free_port()}"
    # no explorer: the drag test sends any robot 0.3 m towards the beacon, which needs it localized
    up = SwarmProcess(["up", "--listen", endpoint, "--http", http, "--log-dir", str(tmp / "logs"), "--quiet",
                       "--explorer", "none"], tmp / "up.log")
    session = open_client(endpoint)
    TOKEN_FILES[http] = tmp / "logs" / "page.token"
    try:
        yield {"up": up, "session": session, "base": f"http://{http}", "endpoint": endpoint, "logs": tmp / "logs"}
    finally:
        session.close()
        up.stop()
        print(up.output()[-3000:])


@pytest.fixture(scope="module")
def page(swarm: dict[str, Any]) -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        pg = browser.new_page(viewport={"width": 1400, "height": 900})
        wait_until(lambda: fetch(swarm["base"] + "/"), 30.0, "the observer's page")
        # as a user follows the link swarm up prints: it logs in, then shows the page
        token = (Path(swarm["logs"]) / "page.token").read_text().strip()
        pg.goto(swarm["base"] + "/login#" + token)
        pg.wait_for_url(swarm["base"] + "/", timeout=15_000)
        try:
            yield pg
        finally:
            browser.close()


LAST_FETCH_ERROR: dict[str, str] = {}
TOKEN_FILES: dict[str, Path] = {}  # page HOST:PORT -> its login token's file


def fetch(url: str) -> bytes:
    """GET from the page as a script: with the token swarm up made (the page commands, so it has a login)."""
    token_file = TOKEN_FILES.get(url.split("/", 3)[2])
    try:
        with urllib.request.urlopen(page_request(url, token_file), timeout=3) as r:
            return bytes(r.read())
    except OSError as exc:
        LAST_FETCH_ERROR[url] = f"{type(exc).__name__}: {exc}"
        return b""


def four_robots(swarm: dict[str, Any], timeout: float = 30.0) -> None:
    """Wait for the page to track the four robots; on time-out say what the page and the observer saw."""
    try:
        wait_until(lambda: len(robots(swarm)) == 4, timeout, "four robots tracked on the page")
    except BaseException:
        status = swarm_cli("get", "swarm/observer/o1/status", "--connect", swarm["endpoint"])
        print("tracked:", sorted(robots(swarm)), "last fetch errors:", LAST_FETCH_ERROR)
        print("observer status:", status.stdout[-2000:], status.stderr[-500:])
        log = Path(swarm["logs"]) / "observer-o1.log"
        print("observer log:", log.read_text()[-3000:] if log.exists() else "(none)")
        raise


def robots(swarm: dict[str, Any]) -> dict[str, dict[str, Any]]:
    doc = json.loads(fetch(swarm["base"] + "/state.json") or b"{}")
    return {r["id"]: r for r in doc.get("robots", [])}


def image_plane(swarm: dict[str, Any], H: np.ndarray) -> ImagePlane:
    """The observer's pixels <-> world through the sim camera's lens (swarm up passes it to the observer)."""
    return ImagePlane(H_image_to_world=H, lens=load_camera_info(Path(swarm["logs"]) / "overhead_camera.yaml"))


def page_point(page: Any, swarm: dict[str, Any], u: float, v: float) -> tuple[float, float]:
    """Where image pixel (u, v) is on the page."""
    box = page.locator("#ui").bounding_box()
    width = json.loads(fetch(swarm["base"] + "/state.json"))["width"]
    s = width / box["width"]
    return box["x"] + u / s, box["y"] + v / s


class Truths:
    def __init__(self, session: zenoh.Session) -> None:
        self.latest: dict[str, list[tuple[int, Pose2]]] = {}
        self.lock = threading.Lock()
        self.sub = session.declare_subscriber(KEYS.pattern("sim_truth"), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        m = decode(Truth, sample.payload.to_bytes(), key)
        with self.lock:
            self.latest.setdefault(KEYS.parse(key).ids["robot"], []).append((m.t, Pose2(m.x, m.y, m.theta)))

    def still_for(self, robot: str, seconds: float) -> bool:
        with self.lock:
            seq = self.latest.get(robot, [])
            if not seq or seq[-1][0] - seq[0][0] < seconds * 1e9:
                return False
            window = [p for t, p in seq if t >= seq[-1][0] - seconds * 1e9]
        return all(math.hypot(p.x - window[0].x, p.y - window[0].y) < 1e-6 for p in window)

    def now(self, robot: str) -> Pose2 | None:
        with self.lock:
            seq = self.latest.get(robot, [])
            return seq[-1][1] if seq else None

    def at(self, robot: str, t_s: float) -> Pose2 | None:
        """The truth sample nearest to time ``t_s`` (s since the epoch), within 0.1 s."""
        with self.lock:
            seq = list(self.latest.get(robot, []))
        if not seq:
            return None
        t, p = min(seq, key=lambda tp: abs(tp[0] - t_s * 1e9))
        return p if abs(t - t_s * 1e9) < 0.1e9 else None


def video_png(page: Any) -> bytes:
    return bytes(page.locator("#video").screenshot())


def test_video_updates(page: Any, swarm: dict[str, Any]) -> None:
    wait_until(lambda: page.evaluate("document.getElementById('video').naturalWidth") > 0, 30.0, "the video")
    first = video_png(page)
    wait_until(lambda: video_png(page) != first, 10.0, "a newer video frame on the page")


def red_pixels(jpeg: bytes) -> int:
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    b, g, r = (img[:, :, i].astype(int) for i in range(3))
    return int(np.count_nonzero((r > 180) & (g < 90) & (b < 90)))


def test_toggling_a_class_changes_the_picture(page: Any, swarm: dict[str, Any]) -> None:
    box = page.locator('[id="c_@axes"] input[type=checkbox]')
    box.wait_for(timeout=20000)
    assert red_pixels(fetch(swarm["base"] + "/frame.jpg")) > 50  # the world's red x axis is drawn
    box.click()
    wait_until(lambda: red_pixels(fetch(swarm["base"] + "/frame.jpg")) < 10, 10.0, "the axes gone from the video")
    box.click()
    wait_until(lambda: red_pixels(fetch(swarm["base"] + "/frame.jpg")) > 50, 10.0, "the axes back")


def loneliest(swarm: dict[str, Any], exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """The tracked robot farthest (in pixels) from any other: a click on it cannot pick another."""
    rs = [r for r in robots(swarm).values() if r["id"] not in exclude]
    def gap(r: dict[str, Any]) -> float:
        others = [math.hypot(r["u"] - o["u"], r["v"] - o["v"]) for o in robots(swarm).values() if o["id"] != r["id"]]
        return min(others, default=1e9)
    return max(rs, key=gap)


def test_clicking_a_robot_stops_it(page: Any, swarm: dict[str, Any]) -> None:
    truths = Truths(swarm["session"])
    try:
        four_robots(swarm)
        target = loneliest(swarm)
        rid = target["id"]
        swarm["clicked"] = rid
        wait_until(lambda: len(truths.latest.get(rid, [])) > 30 and not truths.still_for(rid, 0.3), 10.0,
                   f"{rid} moving")
        def hover() -> bool:  # hover the robot where it is now: its tooltip shows its recent messages
            r = robots(swarm)[rid]
            page.mouse.move(*page_point(page, swarm, r["u"], r["v"]))
            tip = page.locator("#tip")
            return tip.is_visible() and tip.inner_text().startswith(rid) and "behaviour" in tip.inner_text()

        wait_until(hover, 20.0, f"{rid}'s tooltip with its log lines on hover", interval=0.1)
        r = robots(swarm)[rid]
        x, y = page_point(page, swarm, r["u"], r["v"])
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.up()
        def acked() -> bool:
            t = page.locator("#ack").inner_text()
            return t.startswith("command") and f'"id": "{rid}"' in t and '"kind": "stop"' in t and '"ok": true' in t

        try:
            wait_until(acked, 5.0, "the stop acknowledged")
        except BaseException:
            print("ack:", page.locator("#ack").inner_text(), "robot:", r, "now:", robots(swarm).get(rid),
                  "page:", page.evaluate("JSON.stringify(state.robots.map(r => [r.id, r.u, r.v]))"), (x, y))
            raise
        wait_until(lambda: truths.still_for(rid, 0.5), 5.0, f"{rid}'s sim truth to stop moving")
    finally:
        truths.sub.undeclare()


def test_dragging_sends_a_waypoint_the_robot_drives_to(page: Any, swarm: dict[str, Any]) -> None:
    truths = Truths(swarm["session"])
    H = load_homography(Path(swarm["logs"]) / "homography.yaml")
    try:
        four_robots(swarm)

        def heading_settled(rid: str) -> bool:
            # the observer's heading comes from visible motion: a drag while it is off would be
            # turned by its error, so take a robot whose heading agrees with truth, as a user would
            r, true = robots(swarm).get(rid), truths.now(rid)
            return (r is not None and r["theta"] is not None and true is not None
                    and abs(math.degrees(math.remainder(r["theta"] - true.theta, 2 * math.pi))) < 5.0)

        candidates = [r for r in robots(swarm) if r != swarm.get("clicked")]
        rid = wait_until(lambda: next((r for r in candidates if heading_settled(r)), None), 60.0,
                         "a robot tracked with a heading within 5 deg")
        def drag() -> np.ndarray | None:
            """Press on the robot where the page shows it now and drag 0.3 m towards the beacon (inside
            the localization area, and near enough that a few degrees of heading cost a centimetre or
            two); the target, once the page acknowledged the waypoint."""
            page.evaluate("document.getElementById('ack').textContent = ''")
            shown = {r["id"]: r for r in page.evaluate("state.robots")}  # what the page would pick from
            r2 = shown[rid]
            here, centre = np.array([r2["x"], r2["y"]]), np.array([1.5, 1.5])
            towards = centre - here
            target = here + 0.3 * towards / max(float(np.linalg.norm(towards)), 1e-9)
            u, v = image_plane(swarm, H).to_image(target[None, :])[0]
            x0, y0 = page_point(page, swarm, r2["u"], r2["v"])
            x1, y1 = page_point(page, swarm, float(u), float(v))
            page.mouse.move(x0, y0)
            page.mouse.down()
            page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=5)
            page.mouse.move(x1, y1, steps=5)
            page.mouse.up()
            try:
                wait_until(lambda: page.locator("#ack").inner_text().startswith("waypoint"), 3.0,
                           "the waypoint acknowledged")
            except BaseException:
                print("no ack; page robots:", shown, "pressed at", (x0, y0))
                return None
            return target

        # a user whose press missed the moving robot presses again
        target = next((t for t in (drag() for _ in range(3)) if t is not None), None)
        assert target is not None, "three drags, no waypoint acknowledged"
        assert '"ok": true' in page.locator("#ack").inner_text(), page.locator("#ack").inner_text()

        def arrived() -> bool:
            p = truths.now(rid)
            return p is not None and math.hypot(p.x - target[0], p.y - target[1]) < 0.05 and truths.still_for(rid, 0.5)

        wait_until(arrived, 45.0, f"{rid} at the dragged-to point (sim truth within 5 cm)")
    finally:
        truths.sub.undeclare()


def test_calibrating_from_clicked_points_and_setting_the_origin(page: Any, swarm: dict[str, Any]) -> None:
    """Pick 4 floor points in the page and type their positions in a world frame moved by (+1, +0.5) m:
    the robots' served positions follow (against sim truth); then a click at the old origin and a
    drag along the old +x axis put the world frame back. Runs last: it changes H and the file."""
    truths = Truths(swarm["session"])
    H_file = Path(swarm["logs"]) / "homography.yaml"
    H = load_homography(H_file)
    shift = np.array([1.0, 0.5])
    try:
        page.locator("#calPick").click()
        world = np.array([[0.3, 0.3], [2.7, 0.3], [2.7, 2.7], [0.3, 2.7]])
        for i, (u, v) in enumerate(image_plane(swarm, H).to_image(world)):  # where they show in the frames
            page.mouse.click(*page_point(page, swarm, float(u), float(v)))
            row = page.locator("#calTable tr").nth(i)
            row.locator("input.calx").fill(f"{world[i, 0] + shift[0]:.3f}")
            row.locator("input.caly").fill(f"{world[i, 1] + shift[1]:.3f}")
        page.locator("#calFit").click()
        wait_until(lambda: page.locator("#ack").inner_text().startswith("calibrate"), 5.0, "the calibration acked")
        ack = page.locator("#ack").inner_text()
        assert '"ok": true' in ack and '"points": 4' in ack, ack
        assert Path(str(H_file) + ".bak").exists() and not np.allclose(load_homography(H_file), H)

        def served_offset(expected: np.ndarray) -> bool:  # every tracked robot's served world position
            rs = robots(swarm)
            if len(rs) < 4:
                return False
            for rid, r in rs.items():
                true = truths.at(rid, r["t"])  # truth when the observer's frame was taken (it lags under load)
                if true is None or math.hypot(r["x"] - true.x - expected[0], r["y"] - true.y - expected[1]) > 0.03:
                    return False
            return True

        wait_until(lambda: served_offset(shift), 10.0, "robots served in the moved world frame")

        # put the frame back: the old origin is at (1, 0.5) in the new frame; drag along the old +x
        o_px, x_px = image_plane(swarm, H).to_image(np.array([[0.0, 0.0], [1.5, 0.0]]))
        page.locator("#calOrigin").click()
        x0, y0 = page_point(page, swarm, *map(float, o_px))
        x1, y1 = page_point(page, swarm, *map(float, x_px))
        page.mouse.move(x0, y0)
        page.mouse.down()
        page.mouse.move(x1, y1, steps=5)
        page.mouse.up()
        wait_until(lambda: page.locator("#ack").inner_text().startswith("adjust"), 5.0, "the adjustment acked")
        assert '"ok": true' in page.locator("#ack").inner_text()
        wait_until(lambda: served_offset(np.zeros(2)), 10.0, "robots served in the original world frame")
    finally:
        truths.sub.undeclare()
