"""Fixtures shared by the integration tests of one concept across modules."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from robot.serial_motors import SerialMotorController


@pytest.fixture
def drivers() -> Iterator[list[SerialMotorController]]:
    """Motor drivers made by a test (``driver(drivers, url)``), closed after it."""
    made: list[SerialMotorController] = []
    yield made
    for d in made:
        d.close()
