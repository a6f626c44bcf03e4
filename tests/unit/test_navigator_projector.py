"""navigator.projector's image file (what a real projector shows) and navigator.body's pose source."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from navigator.body import BodyParams, NavigatorBody
from navigator.projector import WHITE, ImageFileProjector, Shown, luma
from robot.hardware import EncoderReading
from swarm.core.beacon import BeaconGeometry
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2


def test_the_image_file_shows_the_disks_where_the_geometry_puts_them(tmp_path: Path) -> None:
    out = tmp_path / "beacon.png"
    projector = ImageFileProjector(out, width=800, height=600, pixels_per_metre=500.0)
    geometry = BeaconGeometry(0.45, 0.30, 0.04)
    projector.show(Shown(True, geometry, 0.8))
    image = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert image is not None and image.shape == (600, 800)
    n, _, _, centroids = cv2.connectedComponentsWithStats((image > 100).astype(np.uint8))
    assert n - 1 == 3  # three disks on black
    expected = [(399.5 + x * 500, 299.5 - y * 500) for x, y in geometry.points_in_beacon()]  # pixel centres
    for u, v in expected:
        assert min(math.hypot(u - cu, v - cv) for cu, cv in centroids[1:]) < 0.5
    area = float(image.sum()) / round(255 * 0.8) / 3  # each disk's light, in full pixels
    assert area == pytest.approx(math.pi * (0.04 * 500) ** 2, rel=0.05)
    assert abs(int(image.max()) - round(255 * 0.8)) <= 1  # the brightness asked for
    projector.show(Shown(True, geometry, 0.8))  # the same again: not rewritten
    assert projector.writes == 1
    projector.show(Shown(False, geometry, 0.8))
    dark = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert dark is not None and dark.max() == 0 and projector.writes == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["beacon.png"]  # no temporary left behind


def test_the_image_is_in_the_beacons_colour_and_a_grey_camera_sees_its_luma(tmp_path: Path) -> None:
    out = tmp_path / "beacon.png"
    ImageFileProjector(out, width=800, height=600, pixels_per_metre=500.0).show(
        Shown(True, BeaconGeometry(0.45, 0.30, 0.04), 1.0, (1.0, 0.5, 0.0)))
    image = cv2.imread(str(out), cv2.IMREAD_COLOR)
    assert image is not None
    b, g, r = (int(image[:, :, c].max()) for c in range(3))
    assert (b, g, r) == (0, 128, 255)  # BGR on disk
    assert luma((1.0, 0.5, 0.0)) == pytest.approx(0.299 + 0.5 * 0.587) and luma(WHITE) == pytest.approx(1.0)


def test_an_image_file_that_cannot_hold_the_beacon_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no folder"):
        ImageFileProjector(tmp_path / "missing" / "b.png")
    with pytest.raises(ConfigError, match=r"\.png"):
        ImageFileProjector(tmp_path / "b.jpg")
    small = ImageFileProjector(tmp_path / "b.png", width=200, height=200, pixels_per_metre=1000.0)
    with pytest.raises(ConfigError, match="needs"):
        small.show(Shown(True, BeaconGeometry(), 1.0))


class Wheels:
    """A motor controller that integrates nothing: the test gives the encoder readings."""

    def __init__(self) -> None:
        self.reading: EncoderReading | None = None
        self.sent: list[tuple[float, float]] = []

    def set_wheel_speeds(self, left: float, right: float) -> None:
        self.sent.append((left, right))

    def stop(self) -> None:
        self.sent.append((0.0, 0.0))

    def read_encoders(self) -> EncoderReading | None:
        return self.reading

    def request_encoders(self) -> None:
        pass

    def close(self) -> None:
        pass


def test_the_body_carries_its_start_by_odometry_and_averages_fixes_while_standing() -> None:
    wheels = Wheels()
    body = NavigatorBody(wheels, Pose2(1.0, 2.0, math.pi / 2), BodyParams(wheel_base=0.1))
    wheels.reading = EncoderReading(0, 0.0, 0.0)
    body.update()
    wheels.reading = EncoderReading(10**9, 0.5, 0.5)  # 0.5 m straight ahead: +y in G
    body.update()
    assert body.pose.as_tuple() == pytest.approx((1.0, 2.5, math.pi / 2), abs=1e-9)
    body.begin_stand()
    rng = np.random.default_rng(0)
    for _ in range(100):
        dx, dy = rng.normal(0, 0.005, 2)
        body.external_fix(Pose2(1.01 + dx, 2.49 + dy, math.pi / 2), 10**9, standing=True)
    assert math.hypot(body.pose.x - 1.01, body.pose.y - 2.49) < 0.002  # the mean of 100 fixes of 5 mm
    assert body.fixes == 100


def test_driving_to_a_stop_turns_to_its_heading_last() -> None:
    wheels = Wheels()
    body = NavigatorBody(wheels, Pose2(0.0, 0.0, 0.0), BodyParams(wheel_base=0.1))
    assert not body.drive_to(Pose2(1.0, 0.0, 0.0))
    left, right = wheels.sent[-1]
    assert left > 0 and right > 0 and left == pytest.approx(right)  # straight ahead
    assert not body.drive_to(Pose2(0.0, 0.0, 1.0))  # there, but facing the wrong way: turn in place
    left, right = wheels.sent[-1]
    assert left == pytest.approx(-right) and right > 0
    assert body.drive_to(Pose2(0.0, 0.0, 0.01))  # within the heading tolerance: arrived, wheels stopped
    assert wheels.sent[-1] == (0.0, 0.0)
