"""The lighting configurations of the simulated ceiling: the paper's C1..C5 and C6..C8 beyond it.

C1 every lamp on, curtains closed; C2 every lamp on plus daylight; C3 only the eastern lamps
(x > 1.5 m); C4 only the western ones; C5 every lamp off, daylight only; C6 every lamp dimmed to
35 %; C7 a bright morning (lamps off, strong daylight); C8 dusk (lamps off, little daylight).
How they light the ceiling is ``swarm.sim.ceilings``'; the names are checked by the config too.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm.core.errors import ConfigError


@dataclass(frozen=True)
class Lighting:
    name: str
    description: str
    east: bool  # lamps with x > 1.5 m on
    west: bool  # lamps with x <= 1.5 m on
    daylight: float  # brightness of the daylight through the windows, relative to the lamps' at C1
    lamp_level: float = 1.0  # output of the lamps that are on, relative to C1's


LIGHTINGS: tuple[Lighting, ...] = (
    Lighting("C1", "all lamps on, curtains closed", True, True, 0.0),
    Lighting("C2", "all lamps on, curtains open (daylight)", True, True, 0.9),
    Lighting("C3", "eastern lamps only, curtains closed", True, False, 0.0),
    Lighting("C4", "western lamps only, curtains closed", False, True, 0.0),
    Lighting("C5", "all lamps off, daylight only", False, False, 0.9),
    Lighting("C6", "all lamps dimmed to 35 %, curtains closed", True, True, 0.0, lamp_level=0.35),
    Lighting("C7", "all lamps off, bright morning sun", False, False, 2.2),
    Lighting("C8", "all lamps off, dusk", False, False, 0.25),
)
PAPER_LIGHTINGS = tuple(x.name for x in LIGHTINGS[:5])


def lighting(name: str) -> Lighting:
    for item in LIGHTINGS:
        if item.name == name:
            return item
    raise ConfigError(f"lighting {name!r} is not one of {', '.join(x.name for x in LIGHTINGS)}")
