"""The robots' LED blink keys: the keys file of conventions.md, validated, and a key generator.

    robots:
      - {id: "r1", blue: 2, green: 3}
      - {id: "r2", blue: 3, green: 2, fps: 30}

Ids match ``[A-Za-z0-9_-]{1,32}`` and are unique; ``blue`` and ``green`` are positive integers
(frames); (blue, green) pairs are unique; ``fps`` (optional) is the frame rate the key was made
for. Any violation is a ConfigError naming the file and the entry.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from swarm.config import read_yaml_map
from swarm.errors import ConfigError

ID_RE = re.compile(r"[A-Za-z0-9_-]{1,32}")
MAX_FRAMES = 1000  # a key interval longer than this is surely a typo


@dataclass(frozen=True)
class Key:
    """One robot's key: its id and its blue and green intervals (frames of the observer camera)."""

    id: str
    blue: int
    green: int
    fps: float | None = None

    @property
    def period(self) -> int:
        return self.blue + self.green

    @property
    def pair(self) -> tuple[int, int]:
        return (self.blue, self.green)


def check_keys(keys: Sequence[Key], where: str = "keys") -> list[Key]:
    """Validate a list of keys (ids, intervals, uniqueness); ConfigError naming ``where`` and the entry."""
    ids: dict[str, int] = {}
    pairs: dict[tuple[int, int], int] = {}
    for i, key in enumerate(keys):
        entry = f"{where}: robots[{i}] (id {key.id!r})"
        if not isinstance(key.id, str) or not ID_RE.fullmatch(key.id):
            raise ConfigError(f"{where}: robots[{i}]: id {key.id!r} must match [A-Za-z0-9_-]{{1,32}}")
        for name in ("blue", "green"):
            value = getattr(key, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_FRAMES:
                raise ConfigError(f"{entry}: {name} must be a positive integer number of frames "
                                  f"(1..{MAX_FRAMES}), got {value!r}")
        if key.fps is not None and (isinstance(key.fps, bool) or not isinstance(key.fps, (int, float))
                                    or not math.isfinite(key.fps) or key.fps <= 0):
            raise ConfigError(f"{entry}: fps must be a positive number, got {key.fps!r}")
        if key.id in ids:
            raise ConfigError(f"{entry}: id {key.id!r} is already used by robots[{ids[key.id]}]")
        if key.pair in pairs:
            raise ConfigError(f"{entry}: key (blue {key.blue}, green {key.green}) is already used by "
                              f"robots[{pairs[key.pair]}]; each (blue, green) pair must be unique")
        ids[key.id] = i
        pairs[key.pair] = i
    return list(keys)


def parse_keys(doc: Any, where: str = "keys") -> list[Key]:
    """Keys from the decoded YAML document of a keys file."""
    if not isinstance(doc, dict) or not isinstance(doc.get("robots"), list):
        raise ConfigError(f"{where}: a keys file is a map with a list 'robots' of {{id, blue, green}}")
    if not doc["robots"]:
        raise ConfigError(f"{where}: 'robots' is empty (at least one key is needed)")
    keys: list[Key] = []
    for i, item in enumerate(doc["robots"]):
        if not isinstance(item, dict):
            raise ConfigError(f"{where}: robots[{i}] must be a map {{id, blue, green}}, got {item!r}")
        unknown = set(item) - {"id", "blue", "green", "fps"}
        if unknown:
            raise ConfigError(f"{where}: robots[{i}]: unknown field(s) {sorted(unknown)} (allowed: id, blue, "
                              "green, fps)")
        for name in ("id", "blue", "green"):
            if name not in item:
                raise ConfigError(f"{where}: robots[{i}] has no {name!r}")
        raw_id = item["id"]
        if isinstance(raw_id, int) and not isinstance(raw_id, bool):
            raw_id = str(raw_id)  # `id: 7` in YAML is an int; the id is the text
        keys.append(Key(id=raw_id, blue=item["blue"], green=item["green"], fps=item.get("fps")))
    return check_keys(keys, where)


def load_keys(path: str | Path) -> list[Key]:
    """Read and validate a keys file; ConfigError naming the file and the bad entry."""
    path = Path(path)
    doc = read_yaml_map(path, "keys file", error=ConfigError)
    return parse_keys(doc, str(path))


def dump_keys(keys: Sequence[Key]) -> str:
    """The keys-file YAML text of ``keys``."""
    robots: list[dict[str, Any]] = []
    for k in check_keys(keys):
        entry: dict[str, Any] = {"id": k.id, "blue": k.blue, "green": k.green}
        if k.fps is not None:
            entry["fps"] = k.fps
        robots.append(entry)
    return yaml.safe_dump({"robots": robots}, sort_keys=False, default_flow_style=None)


def generate_keys(n: int, *, prefix: str = "r", window: int = 32, max_corr: float = 0.8,
                  max_interval: int = 8) -> list[Key]:
    """``n`` keys that tell each other apart well: short periods first, each new key correlating
    below ``max_corr`` with every key already chosen over a ``window``-frame code (any phases).

    Ids are ``{prefix}1`` .. ``{prefix}n``. Raises ConfigError when ``n`` such keys do not exist
    with intervals up to ``max_interval`` frames (raise ``max_interval`` or ``max_corr``).
    """
    from observer.codes import pairwise_key_correlation

    if n < 1:
        raise ConfigError(f"generate_keys: n must be positive, got {n}")
    pairs = sorted(((b, g) for b in range(1, max_interval + 1) for g in range(1, max_interval + 1)),
                   key=lambda p: (p[0] + p[1], p))
    corr = pairwise_key_correlation(pairs, window)
    chosen: list[int] = []
    for i in range(len(pairs)):
        if all(corr[i, j] < max_corr for j in chosen):
            chosen.append(i)
            if len(chosen) == n:
                break
    if len(chosen) < n:
        raise ConfigError(f"generate_keys: only {len(chosen)} keys with intervals <= {max_interval} frames "
                          f"correlate below {max_corr} over {window} frames; {n} asked")
    return [Key(id=f"{prefix}{i + 1}", blue=pairs[c][0], green=pairs[c][1]) for i, c in enumerate(chosen)]
