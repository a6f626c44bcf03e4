"""The page's cache is bounded whatever the robots publish: layers per robot, robots, age, classes
(observer.web.cache, observer.overlay_style). A real zenoh session (a lone peer) delivers the puts."""

from __future__ import annotations

import logging
from collections.abc import Iterator

import pytest
import zenoh

from observer.overlay_style import OverlaySettings
from observer.web.cache import RobotCache
from swarm.core.errors import ConfigError
from swarm.core.keys import Keys
from swarm.core.messages import Log, Viz, VizItem
from swarm.core.runtime import BadInput
from swarm.core.schema import encode
from swarm.core.testing import FakeClock, loopback_config, open_config, wait_until

KEYS = Keys()
LOG = logging.getLogger("test.cache")


@pytest.fixture
def session() -> Iterator[zenoh.Session]:
    s = open_config(loopback_config(mode="peer"))
    yield s
    s.close()


def viz(n: int) -> bytes:
    return encode(Viz(t=n + 1, frame="world", items=[VizItem(wkt="POINT (1 1)")]))


def test_layers_robots_and_age_are_bounded(session: zenoh.Session) -> None:
    clock = FakeClock()
    settings = OverlaySettings()
    cache = RobotCache(session=session, keys=KEYS, bad_input=BadInput(LOG), on_class=settings.register,
                       max_layers=8, max_robots=4, age_out_s=30.0, monotonic=clock)
    cache.start()
    try:
        for i in range(3000):  # one robot, 3000 layers: the newest 8 are kept
            session.put(KEYS.robot_viz("r1", f"l{i}"), viz(i))
        wait_until(lambda: ("r1", "l2999") in cache.snapshot().viz, 10.0, "the last layer")
        assert sorted(cache.snapshot().viz) == [("r1", f"l{i}") for i in sorted(range(2992, 3000), key=str)]
        for r in range(10):  # ten robots: the four most recent are kept
            session.put(KEYS.robot_log(f"x{r}"), encode(Log(t=1, level="info", text="hello")))
        wait_until(lambda: "x9" in cache.snapshot().logs, 10.0, "the last robot's log")
        assert sorted(cache.snapshot().logs) == ["x6", "x7", "x8", "x9"]
        clock.advance(31.0)
        seen = cache.snapshot()
        assert not seen.viz and not seen.logs  # aged out
        assert len(settings.snapshot()) <= OverlaySettings.MAX_CLASSES
    finally:
        cache.close()


def test_classes_are_bounded() -> None:
    settings = OverlaySettings()
    for i in range(1000):
        settings.register(f"layer{i}")
    assert len(settings.snapshot()) == OverlaySettings.MAX_CLASSES
    with pytest.raises(ConfigError, match="no room"):
        settings.set("another", visible=False)
    settings.set("layer0", visible=False)  # a known one still changes
