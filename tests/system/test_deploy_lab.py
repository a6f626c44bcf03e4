"""The README's example lab on one machine: `swarm up deploy/examples/lab.yaml --host room1` and
`--host room2` side by side (ports swapped for free ones) form one swarm through the linked routers,
with mutual TLS and access control on: every daemon of both rooms answers `swarm ls`, and the
navigator (in room2) serves fresh poses of the robots of both rooms."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
import zenoh

from swarm.core.testing import ROOT, SwarmProcess, free_port, get_json, swarm_cli, wait_until

pytestmark = pytest.mark.system
ROBOTS = ("r1", "r2", "r3", "r4")


def lab_on_free_ports(tmp: Path) -> Path:
    """The example lab (mutual TLS) on free ports."""
    doc: dict[str, Any] = yaml.safe_load((ROOT / "deploy" / "examples" / "lab.yaml").read_text())
    for router in doc["routers"]:
        router["listen"] = [f"tls/127.0.0.1:{free_port()}" for _ in router["listen"]]
    for obs in doc["observers"]:
        obs["http"] = f"127.0.0.1:{free_port()}"
    path = tmp / "lab.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_the_lab_in_password_mode_is_refused_for_its_linked_routers(tmp_path: Path) -> None:
    """usrpwd authenticates only the side that connects: a linked router would be known by a zenoh
    id anyone can compute, so password mode refuses links and says what to use instead."""
    doc: dict[str, Any] = yaml.safe_load((ROOT / "deploy" / "examples" / "lab.yaml").read_text())
    doc["security"] = {"mode": "password", "passwords": "lab-passwords.yaml"}
    for router in doc["routers"]:
        router["listen"] = [e.replace("tls/", "tcp/") for e in router["listen"]]
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    for args in (("deploy", "check", str(path)), ("up", str(path), "--host", "room2")):
        out = swarm_cli(*args)
        assert out.returncode != 0
        assert "routers[1].links: linked routers need security mode mtls" in out.stderr, out.stderr
        assert "Traceback" not in out.stderr


def test_two_rooms_on_one_machine_form_one_swarm(tmp_path: Path) -> None:
    mode = "mtls"
    path = lab_on_free_ports(tmp_path)
    made = swarm_cli("certs", str(path), "--out", str(tmp_path / "lab-certs"))
    assert made.returncode == 0, made.stderr
    started = time.monotonic()
    rooms = [SwarmProcess(["up", str(path), "--host", h, "--log-dir", str(tmp_path / h)], tmp_path / f"{h}.log")
             for h in ("room1", "room2")]
    operator_conf = tmp_path / "room1" / "config" / "operator-op.json5"
    session: zenoh.Session | None = None
    try:
        wait_until(operator_conf.is_file, 20.0, "room1's rendered configs")

        def everyone_listed() -> bool:
            out = swarm_cli("ls", "--zenoh-config", str(operator_conf), "--timeout", "0.5")
            listed = {tuple(line.split()) for line in out.stdout.splitlines()}
            return {("robot", r) for r in ROBOTS} | {("router", "room1"), ("router", "room2"), ("navigator", "n1"),
                                                     ("sim", "sim"), ("observer", "o1")} <= listed

        wait_until(everyone_listed, 60.0, "every daemon of both rooms in `swarm ls`")
        conf = operator_conf.read_text().split("\n", 1)[1]
        session = zenoh.open(zenoh.Config.from_json5(conf))

        def all_fresh() -> bool:
            replies = get_json(session, "swarm/state?format=json")
            robots = replies[0].get("robots", {}) if replies else {}
            return all(r in robots and robots[r]["x"] is not None and not robots[r]["lost"]
                       and robots[r]["age"] < 1.0 for r in ROBOTS)

        wait_until(all_fresh, 40.0, "the navigator in room2 serving fresh poses of r1..r4")

        # swarm ps over the linked routers: each daemon on its own host, every one healthy
        lab = yaml.safe_load(path.read_text())
        where = {("robot", r["id"]): r["host"] for r in lab["robots"]}
        where |= {("router", r["id"]): r["host"] for r in lab["routers"]}
        where |= {("navigator", n["id"]): n["host"] for n in lab["navigators"]}
        where |= {("host", "room1"): "room1", ("host", "room2"): "room2"}

        def ps_whole() -> dict[tuple[str, str], dict[str, Any]] | None:
            out = swarm_cli("ps", "--zenoh-config", str(operator_conf), "--json", "--timeout", "1.5")
            rows = {(r["role"], r["id"]): r for r in map(json.loads, out.stdout.splitlines())}
            ok = all(k in rows and rows[k]["health"] == "ok" and rows[k]["host"] == h for k, h in where.items())
            return rows if ok else None

        rows = wait_until(ps_whole, 30.0, "swarm ps: every daemon healthy on its own host")
        assert all(r["health"] == "ok" for r in rows.values()), rows
        print(f"two-room lab ({mode}): one swarm, every robot localized, {time.monotonic() - started:.1f} s "
              "after start")
        transport = json.loads(operator_conf.read_text().split("\n", 1)[1])["transport"]
        assert transport["link"]["tls"]["enable_mtls"]
    finally:
        if session is not None:
            session.close()
        codes = []
        for room in rooms:
            room.proc.send_signal(signal.SIGTERM)
        for room in rooms:
            codes.append(room.stop())
            print(f"===== swarm up {room.args[2:]}\n{room.output()[-4000:]}")
        for log in sorted(tmp_path.glob("room*/*.log")):
            print(f"===== {log}\n{log.read_text()[-1500:]}")
    assert codes == [0, 0]
