"""Rendering a deployment: each host's processes, zenoh configs zenoh accepts, and access rules."""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest
import yaml
import zenoh

from swarm.core.errors import DeploymentError
from swarm.core.testing import ROOT
from swarm.deploy.acl import ALL, READ, access_control, grants, router_zid
from swarm.deploy.model import Deployment
from swarm.deploy.render import HostPlan, render_host
from swarm.deploy.schema import parse_deployment

LAB = ROOT / "deploy" / "examples" / "lab.yaml"


def lab(mode: str = "mtls") -> Deployment:
    """The example lab in ``mode``: off, mtls (as written), password (tcp/, rooms unlinked: linked
    routers need mtls) or password-tls (the same over tls/, with the routers' certificates)."""
    doc: dict[str, Any] = copy.deepcopy(yaml.safe_load(LAB.read_text()))
    if mode != "mtls":
        doc["security"] = {"mode": "off"} if mode == "off" else {"mode": "password", "passwords": "pw.yaml"}
        if mode == "password-tls":
            doc["security"]["certs"] = "lab-certs"
        for r in doc["routers"]:
            r["listen"] = [e.replace("tls/", "tcp/") for e in r["listen"]] if mode != "password-tls" else r["listen"]
            if mode.startswith("password"):
                r.pop("links", None)
    return parse_deployment(doc, "lab.yaml", Path("/etc/swarm"))


def passwords(dep: Deployment) -> dict[str, str]:
    return {n: f"pw-of-{n}" for n in dep.principals()}


def configs(plan: HostPlan) -> dict[str, dict[str, Any]]:
    out = {}
    for f in plan.files:
        if f.name.endswith(".json5"):
            out[f.name] = json.loads(f.text.split("\n", 1)[1])
    return out


def test_each_host_runs_its_own_processes(tmp_path: Path) -> None:
    dep = lab()
    room1 = render_host(dep, "room1", out=tmp_path)
    room2 = render_host(dep, "room2", out=tmp_path)
    assert [p.name for p in room1.processes] == ["router room1", "sim sim", "observer o1", "robot r1", "robot r2"]
    assert [p.name for p in room2.processes] == ["router room2", "navigator n1", "robot r3", "robot r4"]
    sim = next(p for p in room1.processes if p.role == "sim")
    assert 'robots=["r1","r2","r3","r4"]' in sim.args and "overhead.id=o1" in sim.args
    r1 = next(p for p in room1.processes if p.id == "r1")
    assert r1.args[:3] == ("robot", "--id", "r1") and "drive.v_max=0.12" in r1.args
    assert str(tmp_path.resolve() / "robot-r1.json5") in r1.args
    assert "operator-op.json5" in configs(room1) and "operator-op.json5" not in configs(room2)
    o1 = next(p for p in room1.processes if p.id == "o1")  # its page commands robots: it has a login
    assert "--http-commands" in o1.args
    token = o1.args[o1.args.index("--http-token-file") + 1]
    assert token == str(tmp_path.resolve() / "observer-o1-page.token")


def test_routers_link_and_clients_dial_their_room(tmp_path: Path) -> None:
    dep = lab()
    c1, c2 = configs(render_host(dep, "room1", out=tmp_path)), configs(render_host(dep, "room2", out=tmp_path))
    assert c1["router-room1.json5"]["listen"]["endpoints"] == ["tls/127.0.0.1:7611"]
    assert c1["router-room1.json5"]["connect"]["endpoints"] == []
    assert c2["router-room2.json5"]["connect"]["endpoints"] == ["tls/127.0.0.1:7611"]
    assert c2["router-room2.json5"]["id"] == router_zid("room2")
    assert c2["robot-r3.json5"]["mode"] == "client"
    assert c2["robot-r3.json5"]["connect"]["endpoints"] == ["tls/127.0.0.1:7612"]
    tls = c2["robot-r3.json5"]["transport"]["link"]["tls"]
    assert tls["enable_mtls"] is True and tls["connect_certificate"] == "/etc/swarm/lab-certs/robot-r3.pem"
    for conf in (*c1.values(), *c2.values()):
        assert conf["scouting"]["multicast"]["enabled"] is False


def test_every_rendered_config_is_accepted_by_zenoh(tmp_path: Path) -> None:
    for mode in ("off", "password", "password-tls", "mtls"):
        dep = lab(mode)
        for host in ("room1", "room2"):
            for name, conf in configs(render_host(dep, host, out=tmp_path, passwords=passwords(dep))).items():
                assert zenoh.Config.from_json5(json.dumps(conf)) is not None, name  # raises on a bad field


def test_password_mode_files(tmp_path: Path) -> None:
    dep = lab("password")
    plan = render_host(dep, "room1", out=tmp_path, passwords=passwords(dep))
    users = next(f for f in plan.files if f.name == "users-room1.txt")
    # the router's dictionary: who connects to it (its devices), no one else
    who = sorted(line.split(":")[0] for line in users.text.splitlines())
    assert users.secret and who == ["host-room1", "observer-o1", "operator-op", "robot-r1", "robot-r2", "sim-sim"]
    c = configs(plan)
    assert c["router-room1.json5"]["transport"]["auth"]["usrpwd"]["dictionary_file"] == str(tmp_path.resolve() /
                                                                                             "users-room1.txt")
    # the host holds no password of another host's principals
    texts = "".join(f.text for f in plan.files)
    assert "pw-of-robot-r3" not in texts and "pw-of-navigator-n1" not in texts and "pw-of-host-room2" not in texts
    assert "pw-of-router-room2" not in texts
    assert c["robot-r1.json5"]["transport"]["auth"]["usrpwd"] == {"user": "robot-r1", "password": "pw-of-robot-r1"}
    assert all(f.secret for f in plan.files if f.name.endswith(".json5"))


def test_mount_gives_a_camera_file(tmp_path: Path) -> None:
    plan = render_host(lab(), "room2", out=tmp_path)
    cam = next(f for f in plan.files if f.name == "robot-r3-camera.yaml")
    doc = yaml.safe_load(cam.text)
    assert doc["mount_yaw"] == 0.0 and "camera_matrix" in doc


def test_access_rules_default_deny_and_own_keys_only() -> None:
    dep = lab("password")
    acl = access_control(dep, "room2")
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    assert all(r["permission"] == "allow" for r in rules.values())
    # the liveliness message types are named explicitly, never left to a default
    liveliness = {"liveliness_token", "declare_liveliness_subscriber", "liveliness_query"}
    assert liveliness <= set(rules["deliver"]["messages"])
    assert set(READ) <= set(ALL) and "put" not in rules["read:robot-r3"]["messages"]
    assert rules["put:robot-r3"]["key_exprs"] == [f"swarm/{k}" for k in grants(dep, "robot", "r3").put]
    assert not any("cmd" in k for k in rules["put:robot-r3"]["key_exprs"])
    assert rules["put:operator-op"]["key_exprs"] == ["swarm/robot/*/cmd"]
    assert rules["put:navigator-n1"]["key_exprs"] == ["swarm/robot/*/pose/global", "swarm/beacon/b1",
                                                      "swarm/navigator/n1/viz/*", "swarm/navigator/n1/recall"]
    assert "swarm/state" in rules["serve:navigator-n1"]["key_exprs"]
    assert rules["token:robot-r3"]["key_exprs"] == ["swarm/alive/robot/r3"]
    assert "swarm/robot/*/cmd" in rules["put:observer-o1"]["key_exprs"]  # the lab's observer has command: true
    writers_of_global = [rid for rid, r in rules.items()
                         if "swarm/robot/*/pose/global" in r["key_exprs"] and "put" in r["messages"]]
    assert writers_of_global == ["put:navigator-n1"]
    subjects = {s["id"]: s for s in acl["subjects"]}
    assert subjects["robot-r3"] == {"id": "robot-r3", "usernames": ["robot-r3"]}
    assert "router-room1" not in subjects  # no links in password mode
    # in mtls both sides of a link show certificates: the rule needs the common name and the zenoh id
    mtls = {s["id"]: s for s in access_control(lab("mtls"), "room2")["subjects"]}
    assert mtls["robot-r3"] == {"id": "robot-r3", "cert_common_names": ["robot-r3"]}
    assert mtls["router-room1"] == {"id": "router-room1", "cert_common_names": ["router-room1"],
                                    "zids": [router_zid("room1")]}


def test_router_zids_are_fixed_and_distinct() -> None:
    assert router_zid("room1") == router_zid("room1") != router_zid("room2")
    assert len(router_zid("room1")) == 16 and router_zid("room1")[0] != "0"


def test_systemd_environment_files(tmp_path: Path) -> None:
    plan = render_host(lab(), "room2", out=tmp_path)
    files = {f.name: f.text for f in plan.files}
    assert "SWARM_ARGS='robot --id r4 --camera sim" in files["robot-r4.env"]
    assert files["router.env"] == files["router-room2.env"]
    assert "SWARM_ARGS='navigator --id n1" in files["navigator-n1.env"]


def test_systemd_units_read_the_rendered_environment_files(tmp_path: Path) -> None:
    names = {f.name for f in render_host(lab(), "room1", out=tmp_path).files}
    units = ROOT / "deploy" / "systemd"
    for unit, env in (("swarm-router.service", "router.env"), ("swarm-robot@.service", "robot-r1.env"),
                      ("swarm-observer@.service", "observer-o1.env")):
        text = (units / unit).read_text()
        assert "ExecStart=/opt/swarm/.venv/bin/swarm $SWARM_ARGS" in text
        line = next(x for x in text.splitlines() if x.startswith("EnvironmentFile="))
        assert line.rsplit("/", 1)[1].replace("%i", env.split("-")[-1].removesuffix(".env")) == env
        assert env in names
    assert (units / "swarm-navigator@.service").is_file()


def test_a_page_beyond_loopback_is_https_with_the_observers_own_certificate(tmp_path: Path) -> None:
    doc: dict[str, Any] = copy.deepcopy(yaml.safe_load(LAB.read_text()))
    doc["observers"][0]["http"] = "0.0.0.0:8081"
    dep = parse_deployment(doc, "lab.yaml", Path("/etc/swarm"))
    o1 = next(p for p in render_host(dep, "room1", out=tmp_path).processes if p.id == "o1")
    certs = dep.security.certs
    assert certs is not None
    assert o1.args[o1.args.index("--http-cert") + 1] == str(certs.resolve() / "observer-o1.pem")
    assert o1.args[o1.args.index("--http-key") + 1] == str(certs.resolve() / "observer-o1.key")
    assert "--http-token-file" in o1.args  # and a login
    plain = next(p for p in render_host(lab(), "room1", out=tmp_path).processes if p.id == "o1")
    assert "--http-cert" not in plain.args  # on loopback: plain HTTP


def test_only_a_mobile_navigator_may_drive_and_light_its_own_body() -> None:
    dep = lab("password")
    assert not any(k.startswith("sim/") for k in grants(dep, "navigator", "n1").put)
    mobile = dataclasses.replace(dep.navigators[0], config=(("motion.kind", "sim"), ("projector.output", "sim")))
    dep = dataclasses.replace(dep, navigators=(mobile, *dep.navigators[1:]))
    assert {k for k in grants(dep, "navigator", "n1").put if k.startswith("sim/")} == {"sim/wheels/n1",
                                                                                        "sim/projector/n1"}


def test_each_role_reads_only_what_it_needs() -> None:
    """A robot's credentials subscribe to its own commands and hardware, the beacons and the
    neighbours' poses; never another robot's commands, camera frames or the sim's truth."""
    dep = lab("password")
    rules = {r["id"]: r for r in access_control(dep, "room2")["rules"]}
    r3 = set(rules["read:robot-r3"]["key_exprs"])
    assert r3 == {"swarm/robot/r3/cmd", "swarm/beacon/*", "swarm/robot/*/pose/beacon", "swarm/navigator/*/recall",
                  "swarm/sim/camera/r3", "swarm/sim/encoders/r3"}
    assert rules["read:robot-r3"]["messages"] == READ and "watch:robot-r3" not in rules
    assert "swarm/alive/robot/*" in rules["watch:navigator-n1"]["key_exprs"]
    assert rules["read:operator-op"]["key_exprs"] == ["swarm/**"]  # the operator reads everything
    assert not any(k == "swarm/**" for rid, r in rules.items() if rid.startswith("read:") and rid != "read:operator-op"
                   for k in r["key_exprs"])
    policies = {p["subjects"][0]: p["rules"] for p in access_control(dep, "room2")["policies"]}
    assert "read:robot-r3" in policies["robot-r3"] and "read:robot-r4" not in policies["robot-r3"]


def test_linked_routers_in_password_mode_are_refused_with_a_way_out() -> None:
    doc: dict[str, Any] = copy.deepcopy(yaml.safe_load(LAB.read_text()))
    doc["security"] = {"mode": "password", "passwords": "pw.yaml"}
    for r in doc["routers"]:
        r["listen"] = [e.replace("tls/", "tcp/") for e in r["listen"]]
    with pytest.raises(DeploymentError, match=r"routers\[1\]\.links: linked routers need security mode mtls"):
        parse_deployment(doc, "lab.yaml", Path("/etc/swarm"))


def test_password_mode_over_tls_shows_the_routers_certificate_and_checks_it(tmp_path: Path) -> None:
    dep = lab("password-tls")
    c = configs(render_host(dep, "room1", out=tmp_path, passwords=passwords(dep)))
    router = c["router-room1.json5"]["transport"]
    assert router["auth"]["usrpwd"]["user"] == "router-room1"
    assert router["link"]["tls"]["listen_certificate"] == "/etc/swarm/lab-certs/router-room1.pem"
    assert "enable_mtls" not in router["link"]["tls"]  # clients prove who they are by password
    robot = c["robot-r1.json5"]["transport"]
    assert robot["auth"]["usrpwd"] == {"user": "robot-r1", "password": "pw-of-robot-r1"}
    assert robot["link"]["tls"] == {"root_ca_certificate": "/etc/swarm/lab-certs/ca.pem"}
    doc: dict[str, Any] = copy.deepcopy(yaml.safe_load(LAB.read_text()))
    doc["security"] = {"mode": "password", "passwords": "pw.yaml"}
    doc["routers"] = [{**r, "links": []} for r in doc["routers"]]
    with pytest.raises(DeploymentError, match=r"routers\[0\]\.listen\[0\]: a tls/ endpoint .* needs security.certs"):
        parse_deployment(doc, "lab.yaml", Path("/etc/swarm"))


def test_a_page_beyond_loopback_in_password_mode_needs_the_deployments_certificates(tmp_path: Path) -> None:
    doc: dict[str, Any] = copy.deepcopy(yaml.safe_load(LAB.read_text()))
    doc["security"] = {"mode": "password", "passwords": "pw.yaml"}
    doc["routers"] = [{**r, "links": [], "listen": [e.replace("tls/", "tcp/") for e in r["listen"]]}
                      for r in doc["routers"]]
    doc["observers"][0]["http"] = "0.0.0.0:8081"
    with pytest.raises(DeploymentError, match=r"observers\[0\]\.http: a page beyond loopback is served over HTTPS"):
        parse_deployment(doc, "lab.yaml", Path("/etc/swarm"))
    doc["security"]["certs"] = "lab-certs"
    dep = parse_deployment(doc, "lab.yaml", Path("/etc/swarm"))
    o1 = next(p for p in render_host(dep, "room1", out=tmp_path, passwords=passwords(dep)).processes if p.id == "o1")
    assert o1.args[o1.args.index("--http-cert") + 1] == "/etc/swarm/lab-certs/observer-o1.pem"
