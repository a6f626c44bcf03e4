"""The beacon locator tests' camera, beacon, locator and renderer (tests.unit.locator.scenes)."""

from __future__ import annotations

import pytest

from robot.beacon_locator import BeaconLocator
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.sim.render import CeilingRenderer
from tests.unit.locator.scenes import BEACON_IN_WORLD, H


@pytest.fixture(scope="module")
def camera() -> UpwardCamera:
    return UpwardCamera(CameraInfo.reference())


@pytest.fixture(scope="module")
def geometry() -> BeaconGeometry:
    return BeaconGeometry()


@pytest.fixture(scope="module")
def locator(camera: UpwardCamera, geometry: BeaconGeometry) -> BeaconLocator:
    return BeaconLocator(camera=camera, geometry=geometry, ceiling_height=H)


@pytest.fixture
def renderer(camera: UpwardCamera, geometry: BeaconGeometry) -> CeilingRenderer:
    return CeilingRenderer(
        camera=camera, ceiling_height=H, geometry=geometry, beacon_in_world=BEACON_IN_WORLD,
        extent=(0.0, 0.0, 3.0, 3.0), seed=1,
    )
