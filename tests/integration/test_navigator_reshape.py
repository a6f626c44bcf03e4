"""Integration test: a real navigator process whose projector is an image file, asked over a real
zenoh router to change its beacon's size: the change is a new epoch announced ahead with a dark
gap, the image switches, poses keep their own epoch's conversion, and bad requests get one clear error."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import zenoh

from swarm.core.keys import Keys
from swarm.core.messages import MSGPACK, Beacon, PoseBeacon, Viz
from swarm.core.schema import decode, encode
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_json, open_client, wait_until

KEYS = Keys()


def ask(session: zenoh.Session, selector: str) -> Beacon | str:
    """The navigator's answer: its announcement, or the error reply's text."""
    for r in session.get(selector, timeout=5.0):
        if r.ok is not None:
            return decode(Beacon, r.ok.payload.to_bytes(), selector)
        return r.err.payload.to_string()
    return "no reply"


def ask_within_rate(session: zenoh.Session, selector: str) -> Beacon | str:
    """``ask``, again while the queryable's rate limit (2 queries/s) says busy."""
    def answered() -> Beacon | str | None:
        answer = ask(session, selector)
        return None if isinstance(answer, str) and answer.startswith("busy") else answer

    got: Beacon | str = wait_until(answered, 10.0, f"an answer to {selector} within the rate limit", interval=0.2)
    return got


def disk_spread(path: Path) -> float:
    """The largest distance between two of the image's disks (pixels)."""
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert image is not None
    n, _, _, centres = cv2.connectedComponentsWithStats((image > 60).astype(np.uint8))
    assert n - 1 == 3
    pts = centres[1:]
    return max(math.dist(p, q) for p in pts for q in pts)


def test_a_change_of_size_is_a_new_epoch_with_a_dark_gap(spawn: Callable[..., SwarmProcess], tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    image = tmp_path / "beacon.png"
    spawn("navigator", "--id", "n1", "--connect", endpoint, f"projector.output=file:{image}",
          "projector.pixels_per_metre=600", "projector.notice=0.3", "projector.latency=0.1")
    spawn("navigator", "--id", "n2", "--beacon-id", "b2", "--connect", endpoint)  # a painted beacon
    try:
        wait_until(lambda: get_json(session, f"{KEYS.navigator_status('n1')}?format=json") and image.exists(),
                   20.0, "navigator n1 up, its image shown")
        wait_until(lambda: get_json(session, f"{KEYS.navigator_status('n2')}?format=json"), 20.0, "n2 up")
        full = disk_spread(image)
        with SampleRecorder(session, KEYS.navigator_viz("n1", "beacon_area"), Viz) as areas:
            drawn = wait_until(lambda: next((a.value for a in areas.snapshot() if a.value.items), None), 5.0,
                               "n1's beacon area drawn")
            assert drawn.frame == "world" and drawn.items[0].wkt.startswith("POLYGON ((")
            assert drawn.items[0].label == "b1 epoch 0"
        with SampleRecorder(session, KEYS.beacon("b1"), Beacon) as announced:
            asked_at = time.time_ns()
            answer = ask(session, f"{KEYS.navigator_beacon('n1')}?scale=0.5")
            assert isinstance(answer, Beacon), answer
            assert answer.epoch == 1 and answer.a == 0.225 and answer.since is not None
            assert answer.since >= asked_at + 0.4e9 - 5e7  # notice + latency ahead: robots learn it first
            ended = wait_until(lambda: next((b.value for b in announced.snapshot()
                                             if b.value.epoch == 0 and b.value.until is not None), None),
                               5.0, "epoch 0's end announced")
            assert ended.until is not None and answer.since - ended.until == 100_000_000  # the dark gap
            wait_until(lambda: abs(disk_spread(image) - full / 2) < 1.0, 5.0, "the image of the half-size beacon")
        # poses keep their own epoch: one of epoch 0 is still converted, one of an unknown epoch is not
        pub = session.declare_publisher(KEYS.robot_pose_beacon("ra"), encoding=zenoh.Encoding(MSGPACK),
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        now = time.time_ns()
        pub.put(encode(PoseBeacon(t=now, beacon="b1", x=0.1, y=0.0, theta=0.0, q=0.9, seq=1, epoch=0)))
        pub.put(encode(PoseBeacon(t=now + 1, beacon="b1", x=0.1, y=0.0, theta=0.0, q=0.9, seq=2, epoch=9)))

        def counters() -> dict:
            status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
            return status[0]["counters"] if status else {}

        wait_until(lambda: counters().get("converted") == 1 and counters().get("ignored_epoch") == 1, 10.0,
                   "one pose converted (epoch 0), one ignored (epoch 9)")
        assert counters()["reshaped"] == 1
        for selector, why in [(f"{KEYS.navigator_beacon('n1')}?scale=abc", "must be numbers"),
                              (f"{KEYS.navigator_beacon('n1')}?scale=0", "must be a positive"),
                              (f"{KEYS.navigator_beacon('n1')}?brightness=2", "brightness must be within"),
                              (f"{KEYS.navigator_beacon('n1')}?colour=1,0", "must be numbers"),
                              (f"{KEYS.navigator_beacon('n1')}?colour=1,0,3", "colour blue must be within"),
                              (f"{KEYS.navigator_beacon('n2')}?scale=0.5", "not this navigator's")]:
            answer = ask_within_rate(session, selector)
            assert isinstance(answer, str) and why in answer, (selector, answer)
        now_answer = ask_within_rate(session, KEYS.navigator_beacon("n1"))  # no parameter: the beacon now
        assert isinstance(now_answer, Beacon) and now_answer.epoch == 1
        orange = ask_within_rate(session, f"{KEYS.navigator_beacon('n1')}?colour=1,0.5,0")  # a colour: a new epoch too
        assert isinstance(orange, Beacon) and orange.epoch == 2, orange

        def image_colour() -> tuple[int, ...]:
            bgr = cv2.imread(str(image), cv2.IMREAD_COLOR)
            return () if bgr is None else tuple(int(bgr[:, :, c].max()) for c in range(3))

        wait_until(lambda: image_colour() == (0, 128, 255), 5.0, "the image in orange (BGR 0, 128, 255)")
    finally:
        session.close()


def test_the_brightness_rises_while_its_robots_do_not_fix_often_enough(spawn: Callable[..., SwarmProcess],
                                                                       tmp_path: Path) -> None:
    """adaptive.fix_rate: a robot that fixes once a second against 5 asked for makes the navigator
    raise its dim beacon step by step (each a new epoch), up to full output."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    image = tmp_path / "beacon.png"
    spawn("navigator", "--id", "n1", "--connect", endpoint, f"projector.output=file:{image}",
          "projector.pixels_per_metre=600", "projector.brightness=0.25", "projector.notice=0.1",
          "announce_period=0.2", "adaptive.fix_rate=5", "adaptive.brightness_step=0.25")
    token = session.liveliness().declare_token(KEYS.alive("robot", "ra"))
    pose = session.declare_publisher(KEYS.robot_pose_beacon("ra"), encoding=zenoh.Encoding(MSGPACK))

    def brightness() -> float:
        epoch = get_json(session, f"{KEYS.beacon('b1')}?format=json")
        pose.put(encode(PoseBeacon(t=time.time_ns(), beacon="b1", x=0.1, y=0.0, theta=0.0, q=0.9,
                                   seq=time.monotonic_ns(), rate=1.0, epoch=epoch[0]["epoch"] if epoch else 0)))
        status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
        return float(status[0]["beacon"]["brightness"]) if status else 0.0

    try:
        wait_until(lambda: brightness() == 0.25, 20.0, "navigator up at brightness 0.25")
        wait_until(lambda: brightness() == 1.0, 20.0, "the brightness raised to full output, step by step")
        shown = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
        assert shown is not None and int(shown.max()) == 255
        status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")[0]
        assert status["counters"]["reshaped"] == 3 and status["beacon"]["epoch"] == 3  # 0.5, 0.75, 1.0
    finally:
        pose.undeclare()
        token.undeclare()
        session.close()
