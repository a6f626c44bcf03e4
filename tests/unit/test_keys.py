"""swarm.core.keys: every key of the contract built and parsed in one place."""

from __future__ import annotations

import inspect
import re

import pytest

from swarm.core.errors import KeyExprError
from swarm.core.keys import KEY_PATTERNS, ROLES, Keys, ParsedKey
from swarm.core.message_kinds import SCHEMA_BY_KIND
from swarm.core.schema import Schema
from tests.unit.test_schema import MESSAGE_MODULES

# a valid value for every slot name that appears in KEY_PATTERNS
SLOT_VALUES = {
    "robot": "r1",
    "layer": "path-plan_2",
    "beacon": "b0",
    "observer": "obs-1",
    "role": "navigator",
    "id": "Nav_01",
    "navigator": "nav1",
}


def slots_of(kind: str) -> dict[str, str]:
    return {name: SLOT_VALUES[name] for name in re.findall(r"\{(\w+)\}", KEY_PATTERNS[kind])}


def test_every_slot_name_has_a_test_value() -> None:
    names = {n for t in KEY_PATTERNS.values() for n in re.findall(r"\{(\w+)\}", t)}
    assert names <= set(SLOT_VALUES), names - set(SLOT_VALUES)


@pytest.mark.parametrize("prefix", ["swarm", "lab/a", "x_1/y-2/z"])
@pytest.mark.parametrize("kind", sorted(KEY_PATTERNS))
def test_build_parse_round_trip(kind: str, prefix: str) -> None:
    keys = Keys(prefix)
    slots = slots_of(kind)
    key = keys.build(kind, **slots)
    assert key == f"{prefix}/" + KEY_PATTERNS[kind].format(**slots)
    assert keys.parse(key) == ParsedKey(kind, slots)


def test_contract_keys_spelled_exactly() -> None:
    k = Keys()
    assert k.robot_pose_beacon("r1") == "swarm/robot/r1/pose/beacon"
    assert k.robot_pose_global("r1") == "swarm/robot/r1/pose/global"
    assert k.robot_odom("r1") == "swarm/robot/r1/odom"
    assert k.robot_viz("r1", "path") == "swarm/robot/r1/viz/path"
    assert k.robot_log("r1") == "swarm/robot/r1/log"
    assert k.robot_cmd("r1") == "swarm/robot/r1/cmd"
    assert k.robot_status("r1") == "swarm/robot/r1/status"
    assert k.beacon("b0") == "swarm/beacon/b0"
    assert k.observer_track("o1", "r2") == "swarm/observer/o1/track/r2"
    assert k.sim_truth("r1") == "swarm/sim/truth/r1"
    assert k.state() == "swarm/state"
    for role in ("robot", "navigator", "observer", "sim", "router"):
        assert k.alive(role, "x1") == f"swarm/alive/{role}/x1"


def test_named_builders_match_build() -> None:
    k = Keys("lab/a")
    assert k.sim_camera("r1") == k.build("sim_camera", robot="r1") == "lab/a/sim/camera/r1"
    assert k.sim_wheels("r1") == "lab/a/sim/wheels/r1"
    assert k.sim_encoders("r1") == "lab/a/sim/encoders/r1"
    assert k.navigator_status("n1") == "lab/a/navigator/n1/status"
    assert k.robot_site("r1") == "lab/a/robot/r1/site"
    assert k.robot_site_learn("r1") == "lab/a/robot/r1/site/learn"
    assert k.sim_lighting() == "lab/a/sim/lighting"


def test_custom_prefix_keys_are_not_parsed_under_another_prefix() -> None:
    lab = Keys("lab/a")
    key = lab.robot_odom("r1")
    assert key == "lab/a/robot/r1/odom"
    assert lab.parse(key) == ParsedKey("robot_odom", {"robot": "r1"})
    with pytest.raises(KeyExprError, match="not under prefix"):
        Keys("swarm").parse(key)
    with pytest.raises(KeyExprError, match="not under prefix"):
        Keys("lab/b").parse(key)


def test_pattern_wildcards() -> None:
    k = Keys()
    assert k.pattern("robot_pose_beacon") == "swarm/robot/*/pose/beacon"
    assert k.pattern("robot_pose_beacon", robot="r1") == "swarm/robot/r1/pose/beacon"
    assert k.pattern("robot_viz") == "swarm/robot/*/viz/*"
    assert k.pattern("robot_viz", layer="path") == "swarm/robot/*/viz/path"
    assert k.pattern("observer_track", observer="o1") == "swarm/observer/o1/track/*"
    assert k.pattern("alive", role="robot") == "swarm/alive/robot/*"
    assert k.pattern("alive") == "swarm/alive/*/*"
    assert k.pattern("state") == "swarm/state"
    assert Keys("lab/a").pattern("sim_truth") == "lab/a/sim/truth/*"


def test_pattern_of_unknown_kind_raises_key_expr_error() -> None:
    # build() raises KeyExprError for an unknown kind; pattern() must use the same error hierarchy.
    with pytest.raises(KeyExprError):
        Keys().pattern("no_such_kind")


@pytest.mark.parametrize("bad", ["a b", "x" * 33, "", "r/1", "r*", "r.1", "é"])
def test_invalid_robot_id_rejected(bad: str) -> None:
    k = Keys()
    with pytest.raises(KeyExprError, match="invalid robot"):
        k.robot_pose_beacon(bad)
    with pytest.raises(KeyExprError):
        k.parse(f"swarm/robot/{bad}/pose/beacon")


def test_id_of_32_characters_accepted() -> None:
    rid = "a" * 32
    assert Keys().parse(Keys().robot_odom(rid)).ids == {"robot": rid}


@pytest.mark.parametrize("bad", ["a b", "x" * 33, ""])
def test_invalid_ids_in_other_slots(bad: str) -> None:
    k = Keys()
    with pytest.raises(KeyExprError):
        k.beacon(bad)
    with pytest.raises(KeyExprError):
        k.observer_track(bad, "r1")
    with pytest.raises(KeyExprError):
        k.alive("robot", bad)
    with pytest.raises(KeyExprError):
        k.navigator_status(bad)


def test_viz_layer_limits() -> None:
    k = Keys()
    assert k.robot_viz("r1", "l" * 64).endswith("/" + "l" * 64)
    for bad in ("l" * 65, "", "a b", "a/b"):
        with pytest.raises(KeyExprError, match="viz layer"):
            k.robot_viz("r1", bad)


@pytest.mark.parametrize("prefix", ["", "/swarm", "swarm/", "a//b", "sw arm", "swarm/*", "swarm/**", "a/$b"])
def test_invalid_prefix(prefix: str) -> None:
    with pytest.raises(KeyExprError, match="invalid key prefix"):
        Keys(prefix)


@pytest.mark.parametrize("role", ["robots", "Robot", "", "observer1", "*"])
def test_invalid_role(role: str) -> None:
    assert role not in ROLES
    with pytest.raises(KeyExprError, match="invalid role"):
        Keys().alive(role, "x1")
    with pytest.raises(KeyExprError):
        Keys().parse(f"swarm/alive/{role}/x1")


def test_build_needs_exactly_the_template_slots() -> None:
    k = Keys()
    with pytest.raises(KeyExprError, match="needs slots"):
        k.build("robot_odom")
    with pytest.raises(KeyExprError, match="needs slots"):
        k.build("robot_odom", robot="r1", layer="x")
    with pytest.raises(KeyExprError, match="unknown key kind"):
        k.build("robot_speed", robot="r1")


@pytest.mark.parametrize(
    "key",
    [
        "other/robot/r1/odom",
        "swarmx/robot/r1/odom",
        "swarm",
        "robot/r1/odom",
    ],
)
def test_keys_not_under_prefix(key: str) -> None:
    with pytest.raises(KeyExprError, match="not under prefix"):
        Keys().parse(key)


@pytest.mark.parametrize(
    "key",
    [
        "swarm/robot/r1/speed",
        "swarm/robot/r1",
        "swarm/robot/r1/pose",
        "swarm/robot/r1/pose/beacon/b1/extra",
        "swarm/robot/r1/pose/local",
        "swarm/",
        "swarm/unknown",
        "swarm/state/extra",
        "swarm/robot/*/odom",
        "swarm/robot//odom",
        "swarm/sim/truth",
        "swarm/lab/a/robot/r1/odom",
    ],
)
def test_keys_not_in_contract(key: str) -> None:
    with pytest.raises(KeyExprError, match="not a key of the contract"):
        Keys().parse(key)


def test_every_key_kind_but_liveliness_has_its_schema() -> None:
    """A generic tool decodes whatever key it parsed (swarm.core.message_kinds), so a new key needs its schema."""
    assert set(KEY_PATTERNS) - {"alive"} == set(SCHEMA_BY_KIND)
    every = {cls for module in MESSAGE_MODULES for _, cls in inspect.getmembers(module, inspect.isclass)
             if issubclass(cls, Schema) and cls is not Schema}
    assert set(SCHEMA_BY_KIND.values()) <= every
