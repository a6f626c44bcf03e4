"""swarm.core.config: defaults < file < flags < KEY=VALUE overrides, each layer validated."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import pytest

from robot.config import RobotConfig
from swarm.core.config import apply_mapping, checked, layer_config, load_config_file, parse_override, to_dict
from swarm.core.errors import ConfigError


@dataclass(frozen=True)
class Drive:
    v_max: float = 0.12
    ticks: int = 100


@dataclass(frozen=True)
class Cfg:
    name: str = "r1"
    rate: float = 10.0
    count: int = 3
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mode: Literal["fast", "slow"] = "fast"
    limit: float | None = None
    drive: Drive = field(default_factory=Drive)


def write(tmp_path: Path, text: str, name: str = "cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults_alone() -> None:
    assert layer_config(Cfg()) == Cfg()


def test_layer_order(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "rate: 20.0\ncount: 5\nmode: slow\ndrive:\n  v_max: 0.2\n  ticks: 7\npose: [1, 2, 3]\n",
    )
    only_file = layer_config(Cfg(), file=path)
    assert only_file == Cfg(rate=20.0, count=5, mode="slow", pose=(1.0, 2.0, 3.0), drive=Drive(0.2, 7))

    with_flags = layer_config(Cfg(), file=path, flags={"rate": 30.0, "drive.v_max": 0.3, "count": None})
    # a flag left at None (not given on the command line) does not override the file
    assert with_flags == Cfg(rate=30.0, count=5, mode="slow", pose=(1.0, 2.0, 3.0), drive=Drive(0.3, 7))

    full = layer_config(
        Cfg(),
        file=path,
        flags={"rate": 30.0, "drive.v_max": 0.3},
        overrides=["rate=40", "drive.ticks=9", "limit=0.5", "pose=[1.5, 1.5, 0.5]"],
    )
    assert full == Cfg(
        rate=40.0, count=5, mode="slow", pose=(1.5, 1.5, 0.5), limit=0.5, drive=Drive(v_max=0.3, ticks=9)
    )
    assert isinstance(full.rate, float)
    assert all(isinstance(v, float) for v in full.pose)


def test_later_override_wins() -> None:
    assert layer_config(Cfg(), overrides=["count=1", "count=2"]).count == 2


def test_nested_override_keeps_sibling_values() -> None:
    cfg = layer_config(Cfg(drive=Drive(v_max=0.5, ticks=42)), overrides=["drive.v_max=0.1"])
    assert cfg.drive == Drive(v_max=0.1, ticks=42)


def test_unknown_key_in_file_names_dotted_key_and_source(tmp_path: Path) -> None:
    path = write(tmp_path, "drive:\n  v_mx: 0.1\n")
    with pytest.raises(ConfigError) as info:
        layer_config(Cfg(), file=path)
    msg = str(info.value)
    assert ": drive.v_mx: unknown field" in msg
    assert str(path) in msg
    assert "v_max" in msg  # the known keys are listed


def test_unknown_key_in_flags_and_overrides_names_source() -> None:
    with pytest.raises(ConfigError, match=r"flags: speed: unknown field"):
        layer_config(Cfg(), flags={"speed": 1.0})
    with pytest.raises(ConfigError) as info:
        layer_config(Cfg(), overrides=["drive.nope=1"])
    assert ": drive.nope: unknown field" in str(info.value)
    assert "override 'drive.nope=1'" in str(info.value)


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("rate=fast", "expected a number"),
        ("rate=true", "expected a number"),
        ("rate=.nan", "finite"),
        ("rate=.inf", "finite"),
        ("count=true", "expected an integer"),
        ("count=1.5", "expected an integer"),
        ("drive.ticks=false", "expected an integer"),
        ("mode=medium", "expected one of fast, slow"),
        ("pose=[1, 2]", "list of 3"),
        ("pose=1.0", "expected a list"),
        ("pose=[1, 2, x]", r"pose\[2\]"),
        ("limit=abc", "expected a number"),
        ("name=[1, 2]", "expected a string"),
        ("drive=3", "drive: expected a map"),
    ],
)
def test_type_errors(override: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as info:
        layer_config(Cfg(), overrides=[override])
    key = override.partition("=")[0]
    assert key in str(info.value)


def test_nan_from_flags_and_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="finite"):
        layer_config(Cfg(), flags={"drive.v_max": math.nan})
    with pytest.raises(ConfigError, match="finite"):
        layer_config(Cfg(), file=write(tmp_path, "rate: .nan\n"))
    with pytest.raises(ConfigError, match="expected an integer"):
        layer_config(Cfg(), flags={"count": True})


def test_optional_float() -> None:
    assert layer_config(Cfg(limit=1.0), overrides=["limit=null"]).limit is None
    assert layer_config(Cfg(), overrides=["limit=2"]).limit == 2.0


def test_string_field_accepts_numbers_as_text() -> None:
    assert layer_config(Cfg(), overrides=["name=42"]).name == "42"


def test_parse_override() -> None:
    assert parse_override("drive.v_max=0.1") == {"drive": {"v_max": 0.1}}
    assert parse_override("a.b.c=1") == {"a": {"b": {"c": 1}}}
    assert parse_override("pose=[1.5, 1.5, 0.5]") == {"pose": [1.5, 1.5, 0.5]}
    assert parse_override("flag=true") == {"flag": True}
    assert parse_override("name=") == {"name": ""}
    assert parse_override("name=a=b") == {"name": "a=b"}
    assert parse_override("name=r1") == {"name": "r1"}
    assert parse_override("text=[unclosed") == {"text": "[unclosed"}  # not YAML: kept as text


@pytest.mark.parametrize("bad", ["novalue", "=3", "a..b=1", ".a=1", "a.=1", ""])
def test_malformed_override(bad: str) -> None:
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_override(bad)
    with pytest.raises(ConfigError):
        layer_config(Cfg(), overrides=[bad])


def test_config_file_not_a_map(tmp_path: Path) -> None:
    path = write(tmp_path, "- rate\n- 3\n")
    with pytest.raises(ConfigError, match="must be a YAML map") as info:
        layer_config(Cfg(), file=path)
    assert str(path) in str(info.value)
    with pytest.raises(ConfigError, match="must be a YAML map"):
        load_config_file(write(tmp_path, "just text\n", "b.yaml"))


def test_config_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config_file(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config_file(write(tmp_path, "rate: [1\n"))
    assert load_config_file(write(tmp_path, "", "empty.yaml")) == {}
    assert layer_config(Cfg(), file=tmp_path / "empty.yaml") == Cfg()


def test_apply_mapping_rejects_non_map() -> None:
    with pytest.raises(ConfigError, match="src: config must be a map"):
        apply_mapping(Cfg(), [1, 2], "src")  # type: ignore[arg-type]


def test_to_dict() -> None:
    d = to_dict(Cfg(pose=(1.0, 2.0, 3.0)))
    assert d == {
        "name": "r1", "rate": 10.0, "count": 3, "pose": [1.0, 2.0, 3.0], "mode": "fast", "limit": None,
        "drive": {"v_max": 0.12, "ticks": 100},
    }
    # and it layers back to the same config
    assert apply_mapping(Cfg(), d, "dict") == Cfg(pose=(1.0, 2.0, 3.0))


def test_a_config_built_in_code_is_held_to_its_declarations() -> None:
    """A daemon checks the config it is given (``checked``): one built in code, not read from a file
    or flags, cannot carry a value its declaration forbids."""
    good = RobotConfig()
    assert checked(good) is good
    bad = replace(good, drive=replace(good.drive, v_max=-1.0))
    with pytest.raises(ConfigError, match=r"RobotConfig: drive.v_max: must be positive, got -1.0"):
        checked(bad, "RobotConfig")
    with pytest.raises(ConfigError, match=r"drive.v_max: expected a finite number"):
        checked(replace(good, drive=replace(good.drive, v_max=math.nan)), "RobotConfig")
