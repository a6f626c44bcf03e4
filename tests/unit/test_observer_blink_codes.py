"""observer.blink_codes: the keys file of conventions.md, validated entry by entry, and the code generator."""

from __future__ import annotations

from pathlib import Path

import pytest

from observer.blink_codes import (
    BlinkCode,
    blink_code_capacity,
    blink_code_pairs,
    dump_blink_codes,
    generate_blink_codes,
    load_blink_codes,
    parse_blink_codes,
)
from swarm.core.errors import ConfigError

GOOD = """\
robots:
  - {id: "r1", blue: 2, green: 3}
  - {id: "r2", blue: 3, green: 2, fps: 30}
  - {id: 7, blue: 1, green: 1}
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "keys.yaml"
    path.write_text(text)
    return path


def test_loads_the_conventions_file(tmp_path: Path) -> None:
    codes = load_blink_codes(write(tmp_path, GOOD))
    assert codes == [BlinkCode("r1", 2, 3), BlinkCode("r2", 3, 2, fps=30), BlinkCode("7", 1, 1)]
    assert codes[0].period == 5 and codes[1].pair == (3, 2)


def test_round_trip(tmp_path: Path) -> None:
    codes = load_blink_codes(write(tmp_path, GOOD))
    assert load_blink_codes(write(tmp_path, dump_blink_codes(codes))) == codes


@pytest.mark.parametrize(("entry", "needle"), [
    ('{id: "r 1", blue: 2, green: 3}', "robots[2].id: expected an id of 1 to 32 letters"),
    ('{id: "' + "x" * 33 + '", blue: 2, green: 3}', "robots[2].id: expected an id"),
    ('{id: "r9", blue: 0, green: 3}', "robots[2].blue: must be within [1, 1000], got 0"),
    ('{id: "r9", blue: 2, green: -1}', "robots[2].green: must be within [1, 1000], got -1"),
    ('{id: "r9", blue: 2.5, green: 3}', "robots[2].blue: expected an integer, got 2.5"),
    ('{id: "r9", blue: true, green: 3}', "robots[2].blue: expected an integer, got True"),
    ('{id: "r9", blue: 3, green: 2}', "already used by robots[1]"),
    ('{id: "r1", blue: 4, green: 4}', "id 'r1' is already used by robots[0]"),
    ('{id: "r9", blue: 4}', "robots[2].green: missing (required)"),
    ('{id: "r9", blue: 4, green: 4, colour: red}', "robots[2].colour: unknown field"),
    ('{id: "r9", blue: 4, green: 4, fps: -3}', "robots[2].fps: must be positive, got -3.0"),
    ('"r9"', "robots[2]: expected a map, got 'r9'"),
])
def test_bad_entries_name_the_file_and_the_entry(tmp_path: Path, entry: str, needle: str) -> None:
    path = write(tmp_path, GOOD.replace('{id: 7, blue: 1, green: 1}', entry))
    with pytest.raises(ConfigError) as err:
        load_blink_codes(path)
    assert str(path) in str(err.value) and "robots[2]" in str(err.value) and needle in str(err.value)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read keys file"):
        load_blink_codes(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_blink_codes(write(tmp_path, "robots: [\n"))
    with pytest.raises(ConfigError, match="a list 'robots'"):
        load_blink_codes(write(tmp_path, "H_image_to_world: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"))
    with pytest.raises(ConfigError, match=r"robots: must not be empty"):
        parse_blink_codes({"robots": []})


def test_generated_codes_are_valid_and_survive_a_one_frame_slip() -> None:
    codes = generate_blink_codes(40, fps=30.0)
    assert [k.id for k in codes] == [f"r{i}" for i in range(1, 41)]
    assert len({k.pair for k in codes}) == 40 and all(k.fps == 30.0 for k in codes)
    assert min(min(k.blue, k.green) for k in codes) >= 2  # a switch inside a frame leaves a pure frame
    pairs = {k.pair for k in codes}
    for b, g in pairs:  # one frame more or less in either run is nobody's code
        assert not {(b + 1, g), (b - 1, g), (b, g + 1), (b, g - 1)} & pairs
    assert [k.pair for k in codes[:4]] == [(2, 2), (3, 3), (2, 4), (4, 2)]  # short periods first
    assert blink_code_pairs(8) == [(2, 2), (3, 3), (2, 4), (4, 2), (4, 4), (3, 5), (5, 3), (2, 6), (6, 2)]
    with pytest.raises(ConfigError, match="positive"):
        generate_blink_codes(0)


def test_blink_code_capacity_grows_with_the_robots() -> None:
    small, big = blink_code_capacity(8), blink_code_capacity(40)
    assert small["max_period"] == 8 and big["max_period"] == 16
    # the slowest code: its first partial run, then runs spanning 24 frames and two periods
    assert small["frames_to_identify"] == 6 + 24 and big["frames_to_identify"] == 10 + 32
    assert blink_code_capacity(100)["frames_to_identify"] > big["frames_to_identify"]
