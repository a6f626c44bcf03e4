"""The deployment file's schema: the example lab parses, and every bad field is named by its path."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from swarm.core.errors import DeploymentError
from swarm.core.testing import ROOT
from swarm.deploy.render import render_host
from swarm.deploy.schema import load_deployment, parse_deployment

LAB = ROOT / "deploy" / "examples" / "lab.yaml"


def lab() -> dict[str, Any]:
    return copy.deepcopy(yaml.safe_load(LAB.read_text()))


def test_example_lab_parses() -> None:
    dep = load_deployment(LAB)
    assert dep.security.mode == "mtls" and dep.security.certs == LAB.parent / "lab-certs"
    assert [r.id for r in dep.routers] == ["room1", "room2"] and dep.routers[1].links == ("room1",)
    assert {r.id: r.host for r in dep.robots} == {"r1": "room1", "r2": "room1", "r3": "room2", "r4": "room2"}
    assert "robot-r3" in dep.principals() and "router-room1" in dep.principals()


def _set(doc: dict[str, Any], path: str, value: Any) -> None:
    node: Any = doc
    parts = path.split(".")
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node[part]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    elif value is ...:
        del node[last]
    else:
        node[last] = value


CASES = [
    ("robots.2.serial", 5, "lab.yaml: robots[2].serial: expected a string, got 5"),
    ("robots.0.id", "bad id!", "lab.yaml: robots[0].id: expected an id ([A-Za-z0-9_-]{1,32}), got 'bad id!'"),
    ("robots.1.wheels", 2, "lab.yaml: robots[1].wheels: unknown field"),
    ("robots.1.host", ..., "lab.yaml: robots[1].host: missing (required)"),
    ("robots.1.host", "kitchen", "lab.yaml: robots[1].host: no host 'kitchen'"),
    ("robots.1.router", "room9", "lab.yaml: robots[1].router: no router 'room9'"),
    ("robots.1.id", "r1", "lab.yaml: robots[1].id: duplicate 'r1'"),
    ("robots.0.motors", {"v_max": -1}, "lab.yaml: robots[0].motors.v_max: must be positive, got -1.0"),
    ("robots.0.mount", {"yaw": "left"}, "lab.yaml: robots[0].mount.yaw: expected a number, got 'left'"),
    ("robots.0.behaviour", "dance", "lab.yaml: robots[0].behaviour: expected one of wander, idle, tour, got 'dance'"),
    ("routers.0.listen", ["tcp/127.0.0.1:7611"], "lab.yaml: routers[0].listen[0]: security mode mtls needs tls/"),
    ("routers.0.listen", ["udp/x"],
     "lab.yaml: routers[0].listen[0]: expected a zenoh endpoint tcp/HOST:PORT or tls/HOST:PORT, got 'udp/x'"),
    ("routers.0.listen", [], "lab.yaml: routers[0].listen: a router needs at least one endpoint"),
    ("routers.1.links", ["room2"], "lab.yaml: routers[1].links[0]: 'room2' is not another router"),
    ("security.mode", "maybe", "lab.yaml: security.mode: expected one of off, password, mtls, got 'maybe'"),
    ("security.certs", ..., "lab.yaml: security.certs: required with mode mtls"),
    ("security", {"mode": "password"}, "lab.yaml: security.passwords: required with mode password"),
    ("observers.0.http", "nowhere", "lab.yaml: observers[0].http: expected HOST:PORT, got 'nowhere'"),
    ("observers.0.host", "room2", "lab.yaml: observers[0].host: an observer of the sim's camera"),
    ("sims", [], "lab.yaml: robots[0].camera: camera sim needs a sim"),
    ("prefix", "a//b", "lab.yaml: prefix: expected a key prefix (chunks of [A-Za-z0-9_-] separated by '/'), "
                       "got 'a//b'"),
    ("hosts", ..., "lab.yaml: hosts: missing (required)"),
]


@pytest.mark.parametrize(("path", "value", "message"), CASES, ids=[c[0] for c in CASES])
def test_bad_field_is_named(path: str, value: Any, message: str) -> None:
    doc = lab()
    _set(doc, path, value)
    with pytest.raises(DeploymentError) as err:
        parse_deployment(doc, "lab.yaml")
    assert str(err.value).startswith(message), str(err.value)


def test_security_off_reads_a_bare_yaml_off() -> None:
    doc = lab()
    doc["security"] = yaml.safe_load("{mode: off}")
    doc["routers"][0]["listen"] = ["tcp/127.0.0.1:7611"]
    doc["routers"][1]["listen"] = ["tcp/127.0.0.1:7612"]
    assert parse_deployment(doc, "lab.yaml").security.mode == "off"


def test_bad_daemon_config_key_is_named_at_render(tmp_path: Path) -> None:
    doc = lab()
    doc["robots"][0]["config"] = {"drive.v_maxx": 0.1}
    dep = parse_deployment(doc, "lab.yaml")
    with pytest.raises(DeploymentError, match=r"lab.yaml: robots\[0\].config: drive.v_maxx: unknown field"):
        render_host(dep, "room1", out=tmp_path)


def test_unknown_host_at_render(tmp_path: Path) -> None:
    with pytest.raises(DeploymentError, match="no host 'attic'"):
        render_host(parse_deployment(lab(), "lab.yaml"), "attic", out=tmp_path)


def test_unreadable_file_is_one_clear_error(tmp_path: Path) -> None:
    (tmp_path / "bad.yaml").write_text("hosts: [")
    with pytest.raises(DeploymentError, match=r"bad\.yaml: not valid YAML"):
        load_deployment(tmp_path / "bad.yaml")
    with pytest.raises(DeploymentError, match="cannot read the deployment file"):
        load_deployment(tmp_path / "missing.yaml")
