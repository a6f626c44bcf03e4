"""Profiles of the simulated world: ``realistic`` (the default: every effect on) and ``ideal``
(every effect off, for debugging), as config values.

A profile maps to the 'off' values of a list of effect keys per config section
(``EFFECTS_OFF``): ``profile_values("ideal")`` is ``{"overhead": {"drop_rate": 0.0, ...}}``.
A section's effects register here (the overhead camera's: swarm.sim.realism.OVERHEAD_OFF); add a
section's keys to ``EFFECTS_OFF`` to have the ideal profile switch them off too.

``layer_sim_config`` layers ``swarm sim``'s config with the profile first: the profile's values
replace the defaults, then the file, flags and KEY=VALUE overrides apply on top, so
``--profile ideal overhead.jpeg_quality=70`` is the ideal world with compression only.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from swarm.core.config import apply_mapping, layer_config
from swarm.core.errors import ConfigError
from swarm.sim.config import SimConfig
from swarm.sim.realism import OVERHEAD_OFF

PROFILES = ("realistic", "ideal")

# per config section of SimConfig: effect key -> its 'off' value
EFFECTS_OFF: dict[str, dict[str, Any]] = {
    "overhead": {k: v for k, v in OVERHEAD_OFF.items() if k != "close_passes"},  # a clip's, not the sim's
    # the ceiling's lighting effects and the robots' cameras' auto-exposure (swarm.sim.ceilings, render)
    "scene": {"lamp_level": 1.0, "failing_lamp": -1, "day_swing": 0.0, "auto_exposure": False},
    # the projector's optics (swarm.sim.projector_optics)
    "beacon": {"defocus": 0.0, "vignetting": 0.0, "ambient": 0.0, "tilt_x": 0.0, "tilt_y": 0.0},
}
# top-level keys of SimConfig: a mobile navigator's wheels (swarm.sim.world)
TOP_OFF: dict[str, Any] = {"navigator_wheel_error": 0.0}


def profile_values(profile: str) -> dict[str, Any]:
    """The config values (section -> key -> value, and top-level key -> value) a profile sets;
    ConfigError for an unknown one."""
    if profile not in PROFILES:
        raise ConfigError(f"profile {profile!r} is not one of {', '.join(PROFILES)}")
    if profile == "realistic":
        return {}
    return {**copy.deepcopy(EFFECTS_OFF), **TOP_OFF}


def apply_profile(cfg: SimConfig, profile: str) -> SimConfig:
    """``cfg`` with ``profile``'s values (and ``profile`` itself) set."""
    values: dict[str, Any] = dict(profile_values(profile))
    values["profile"] = profile
    return apply_mapping(cfg, values, f"profile {profile}")


def layer_sim_config(*, file: str | Path | None = None, flags: Mapping[str, Any] | None = None,
                     overrides: Iterable[str] = ()) -> SimConfig:
    """defaults < profile < file < flags < KEY=VALUE overrides (the profile from any of the latter)."""
    overrides = list(overrides)
    first = layer_config(SimConfig(), file=file, flags=flags, overrides=overrides)
    if first.profile == "realistic":
        return first
    return layer_config(apply_profile(SimConfig(), first.profile), file=file, flags=flags, overrides=overrides)
