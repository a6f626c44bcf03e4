"""The system tests' shared `swarm up` (tests/system/swarm_up_rig.py): started by the first test
that asks for it, kept for the package's tests, replaced when a test has stopped it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import zenoh

from swarm.core.testing import SwarmProcess, wait_until
from tests.system.swarm_up_rig import Up, all_localized


@pytest.fixture(scope="package")
def ups(tmp_path_factory: pytest.TempPathFactory) -> Iterator[list[Up]]:
    """The system tests' `swarm up`s: one, unless a test stopped it (shared by test_swarm_record and
    test_swarm_up, which run in that order)."""
    made: list[Up] = []
    try:
        yield made
    finally:
        for up in made:
            up.close()


@pytest.fixture
def swarm(ups: list[Up], tmp_path_factory: pytest.TempPathFactory) -> tuple[SwarmProcess, str, zenoh.Session]:
    """The running `swarm up` (a new one if the last was stopped), once r1..r4 are localized."""
    if not ups or ups[-1].proc.proc.poll() is not None:
        ups.append(Up(tmp_path_factory.mktemp("up")))
    up = ups[-1]
    wait_until(lambda: all_localized(up.session), 60.0, "swarm/state to list r1..r4 localized")
    return up.proc, up.endpoint, up.session
