"""robot.sites.homing: the sub-pixel shift, and the robot's pose against a site's learned
pose from its templates, on the sim's renders of its sites (seeded)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from robot.sites.homing import refined_shift, site_offset
from robot.sites.learning import learn
from robot.sites.model import SitesMap
from robot.sites.recognition import Params, Recognizer
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.geometry import Pose2
from swarm.sim.ceilings import SPOTS, SiteViews, default_site_views
from swarm.sim.config import SimConfig

SIZE = (320, 240)


def test_a_shift_is_found_to_a_fraction_of_a_pixel() -> None:
    rng = np.random.default_rng(0)
    scene = cv2.GaussianBlur(rng.normal(0, 1, (200, 200)).astype(np.float32), (0, 0), 2.5)
    patch = scene[80:112, 70:102].copy()
    shifted = cv2.warpAffine(scene, np.float32([[1, 0, 0.3], [0, 1, -0.4]]), (200, 200), flags=cv2.INTER_CUBIC)
    x, y = refined_shift(shifted, patch, 70, 80) or (math.nan, math.nan)
    assert x == pytest.approx(70.3, abs=0.08) and y == pytest.approx(79.6, abs=0.08)
    assert refined_shift(shifted, patch, 0, 80) is None  # no neighbour at the edge


@pytest.fixture(scope="module")
def homing() -> tuple[SiteViews, Recognizer]:
    views = default_site_views(seed=0)
    m = SitesMap()
    for name in ("s1", "s2", "s5"):
        m = learn(m, name, views.render(SPOTS[name], "C1", SIZE), n=3, k=64, shift=32).map
    return views, Recognizer(m, Params())


@pytest.mark.parametrize("site, offset", [("s1", (0.04, -0.03, 2.0)), ("s2", (-0.06, 0.02, -1.5)),
                                          ("s5", (0.0, 0.07, 0.5))])
def test_the_robot_finds_its_pose_against_the_learned_one(homing: tuple[SiteViews, Recognizer], site: str,
                                                         offset: tuple[float, float, float]) -> None:
    views, rec = homing
    camera = UpwardCamera(CameraInfo.reference().scaled(*SIZE))
    learned = SPOTS[site]
    dx, dy, deg = offset
    c, s = math.cos(learned.theta), math.sin(learned.theta)
    at = Pose2(learned.x + c * dx - s * dy, learned.y + s * dx + c * dy, learned.theta + math.radians(deg))
    found = site_offset(rec, views.render(at, "C2", SIZE), site, camera, ceiling_height=SimConfig().ceiling)
    assert found is not None and found.templates >= 2
    assert math.hypot(found.pose.x - dx, found.pose.y - dy) < 0.01
    assert abs(math.degrees(found.pose.theta) - deg) < 0.5


def test_no_estimate_where_the_site_is_not_matched(homing: tuple[SiteViews, Recognizer]) -> None:
    views, rec = homing
    camera = UpwardCamera(CameraInfo.reference().scaled(*SIZE))
    far = SPOTS["s5"]
    view = views.render(Pose2(far.x + 0.5, far.y, far.theta), "C1", SIZE)
    assert site_offset(rec, view, "s1", camera, ceiling_height=SimConfig().ceiling) is None
