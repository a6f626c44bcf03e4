"""The robots' LED blink codes: the keys file of conventions.md, validated, and a blink-code generator.

    robots:
      - {id: "r1", blue: 2, green: 3}
      - {id: "r2", blue: 3, green: 2, fps: 30}

Ids match ``[A-Za-z0-9_-]{1,32}`` and are unique; ``blue`` and ``green`` are integers of frames
(1 to 1000); (blue, green) pairs are unique; ``fps`` (optional) is the frame rate the code was made
for. Each entry is declared once (``BlinkCode``) and validated by the one engine (swarm.core.fields);
any violation is a ConfigError naming the file and the field: ``keys.yaml: robots[2].blue: ...``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml

from swarm.core.config import read_yaml_map
from swarm.core.errors import ConfigError, FieldError
from swarm.core.fields import Meta, convert, positive, within
from swarm.core.keys import ID_RE

MAX_FRAMES = 1000  # a blink-code interval longer than this is surely a typo


BlinkCodeId = Annotated[str, Meta(pattern=ID_RE.pattern, description="an id of 1 to 32 letters, digits, _ or -")]
Frames = Annotated[int, within(1, MAX_FRAMES, "frames")]


@dataclass(frozen=True)
class BlinkCode:
    """One robot's blink code: its id and its blue and green intervals (frames of the observer camera)."""

    id: BlinkCodeId
    blue: Frames
    green: Frames
    fps: Annotated[float, positive("the frame rate the code was made for")] | None = None

    @property
    def period(self) -> int:
        return self.blue + self.green

    @property
    def pair(self) -> tuple[int, int]:
        return (self.blue, self.green)


@dataclass(frozen=True)
class KeysFile:
    """A keys file: the robots' blink codes (conventions.md)."""

    robots: Annotated[list[BlinkCode], Meta(min_length=1, description="at least one blink code")]


def check_blink_codes(codes: Sequence[BlinkCode], where: str = "blink codes") -> list[BlinkCode]:
    """Validate a list of blink codes (each against its declaration, then the ids' and the codes'
    uniqueness); ConfigError naming ``where`` and the entry."""
    try:
        convert({"robots": [dataclasses.asdict(c) for c in codes]}, KeysFile)
    except FieldError as exc:
        raise ConfigError(exc.problem.message(where)) from None
    return _unique(list(codes), where)


def _unique(codes: list[BlinkCode], where: str) -> list[BlinkCode]:
    ids: dict[str, int] = {}
    pairs: dict[tuple[int, int], int] = {}
    for i, code in enumerate(codes):
        entry = f"{where}: robots[{i}] (id {code.id!r})"
        if code.id in ids:
            raise ConfigError(f"{entry}: id {code.id!r} is already used by robots[{ids[code.id]}]")
        if code.pair in pairs:
            raise ConfigError(f"{entry}: blink code (blue {code.blue}, green {code.green}) is already used by "
                              f"robots[{pairs[code.pair]}]; each (blue, green) pair must be unique")
        ids[code.id] = i
        pairs[code.pair] = i
    return codes


def parse_blink_codes(doc: Any, where: str = "keys file") -> list[BlinkCode]:
    """Blink codes from the decoded YAML document of a keys file (``id: 7`` is the id "7")."""
    if not isinstance(doc, dict) or "robots" not in doc:
        raise ConfigError(f"{where}: a keys file is a map with a list 'robots' of {{id, blue, green}}")
    try:
        read: KeysFile = convert(doc, KeysFile, numbers_as_str=True)
    except FieldError as exc:
        raise ConfigError(exc.problem.message(where)) from None
    return _unique(read.robots, where)


def load_blink_codes(path: str | Path) -> list[BlinkCode]:
    """Read and validate a keys file; ConfigError naming the file and the bad entry."""
    path = Path(path)
    doc = read_yaml_map(path, "keys file", error=ConfigError)
    return parse_blink_codes(doc, str(path))


def dump_blink_codes(codes: Sequence[BlinkCode]) -> str:
    """The keys-file YAML text of ``codes``."""
    robots: list[dict[str, Any]] = []
    for k in check_blink_codes(codes):
        entry: dict[str, Any] = {"id": k.id, "blue": k.blue, "green": k.green}
        if k.fps is not None:
            entry["fps"] = k.fps
        robots.append(entry)
    return yaml.safe_dump({"robots": robots}, sort_keys=False, default_flow_style=None)


MIN_INTERVAL = 2  # frames: a switch inside a frame mixes it, so a one-frame interval may show no pure frame


def blink_code_pairs(max_period: int, *, min_interval: int = MIN_INTERVAL) -> list[tuple[int, int]]:
    """Every (blue, green) pair of a one-slip-distinct set of blink codes up to ``max_period``
    frames, shortest periods first, the most balanced first within a period.

    A dropped or doubled frame changes one run by one frame, so it changes blue + green by one:
    taking only pairs of even period, no code turns into another under one slip (any two differ
    by at least two frames in all), and both intervals are at least ``min_interval`` frames.
    """
    pairs = [(b, g) for b in range(min_interval, max_period + 1) for g in range(min_interval, max_period + 1)
             if (b + g) % 2 == 0 and b + g <= max_period]
    return sorted(pairs, key=lambda p: (p[0] + p[1], abs(p[0] - p[1]), p))


def blink_code_capacity(n: int, *, min_interval: int = MIN_INTERVAL, min_span: float = 24.0) -> dict[str, float]:
    """What ``n`` generated blink codes cost: the longest period (frames) and the frames needed to
    identify the slowest of them: its first, partial run (the LED is seen from any phase), then
    complete runs spanning ``min_span`` frames and at least two periods."""
    if n < 1:
        raise ConfigError(f"blink code capacity: n must be positive, got {n}")
    period = 2 * min_interval
    while len(blink_code_pairs(period, min_interval=min_interval)) < n:
        period += 2
    pairs = blink_code_pairs(period, min_interval=min_interval)[:n]
    worst = max(max(b, g) + max(min_span, 2.0 * (b + g)) for b, g in pairs)
    return {"robots": n, "max_period": max(b + g for b, g in pairs), "frames_to_identify": worst}


def generate_blink_codes(n: int, *, prefix: str = "r", min_interval: int = MIN_INTERVAL,
                         fps: float | None = None) -> list[BlinkCode]:
    """``n`` blink codes for real LEDs: intervals of at least ``min_interval`` frames, distinct under a
    one-frame slip (``blink_code_pairs``), short periods first. Ids are ``{prefix}1`` .. ``{prefix}n``;
    ``fps``, if given, is written with each code (the rate the codes count frames of)."""
    if n < 1:
        raise ConfigError(f"generate_blink_codes: n must be positive, got {n}")
    if n > MAX_GENERATED:
        raise ConfigError(f"generate_blink_codes: at most {MAX_GENERATED} codes, {n} asked")
    if min_interval < 1:
        raise ConfigError(f"generate_blink_codes: min_interval must be >= 1 frame, got {min_interval}")
    cap = blink_code_capacity(n, min_interval=min_interval)
    pairs = blink_code_pairs(int(cap["max_period"]), min_interval=min_interval)[:n]
    return [BlinkCode(id=f"{prefix}{i + 1}", blue=b, green=g, fps=fps) for i, (b, g) in enumerate(pairs)]


MAX_GENERATED = 1000
