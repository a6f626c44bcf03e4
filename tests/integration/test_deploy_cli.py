"""swarm deploy / swarm certs / swarm up FILE at the command line: files written, one-line errors."""

from __future__ import annotations

import json
import stat
from pathlib import Path

import yaml

from swarm.cli.deploy import missing_certs
from swarm.core.testing import ROOT, swarm_cli
from swarm.deploy.schema import load_deployment

LAB = ROOT / "deploy" / "examples" / "lab.yaml"


def copy_lab(tmp: Path, **changes: object) -> Path:
    doc = yaml.safe_load(LAB.read_text())
    doc.update(changes)
    path = tmp / "lab.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_render_writes_every_config_of_the_host(tmp_path: Path) -> None:
    path = copy_lab(tmp_path)
    missing = swarm_cli("deploy", "render", str(path), "--host", "room2", "--out", str(tmp_path / "out"))
    assert missing.returncode == 0 and missing.stderr.count("\n") == 1  # rendered for inspection, with a warning
    assert "no certificate for" in missing.stderr and f"swarm certs {path}" in missing.stderr
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    refused = swarm_cli("up", str(path), "--host", "room2", env={"TMPDIR": str(tmp)})  # but not run
    assert refused.returncode == 1 and "no certificate for" in refused.stderr
    assert list(tmp.iterdir()) == []  # and its refused start left no log folder behind
    assert swarm_cli("certs", str(path), "--out", str(tmp_path / "lab-certs")).returncode == 0
    key = tmp_path / "lab-certs" / "robot-r3.key"
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    out = swarm_cli("deploy", "render", str(path), "--host", "room2", "--out", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    assert "robot r3: swarm robot --id r3" in out.stdout
    router = json.loads((tmp_path / "out" / "router-room2.json5").read_text().split("\n", 1)[1])
    assert router["mode"] == "router" and router["access_control"]["default_permission"] == "deny"
    assert sorted(p.name for p in (tmp_path / "out").glob("*.json5")) == [
        "host-room2.json5", "navigator-n1.json5", "robot-r3.json5", "robot-r4.json5", "router-room2.json5"]


def test_password_mode_passwords_and_render(tmp_path: Path) -> None:
    doc = yaml.safe_load(LAB.read_text())
    doc["security"] = {"mode": "password", "passwords": "pw.yaml"}
    for r in doc["routers"]:
        r["listen"] = [e.replace("tls/", "tcp/") for e in r["listen"]]
        r.pop("links", None)  # linked routers need mtls
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert "passwords" in swarm_cli("deploy", "render", str(path), "--host", "room1").stderr
    made = swarm_cli("deploy", "passwords", str(path))
    assert made.returncode == 0, made.stderr
    assert stat.S_IMODE((tmp_path / "pw.yaml").stat().st_mode) == 0o600
    first = yaml.safe_load((tmp_path / "pw.yaml").read_text())
    assert swarm_cli("deploy", "passwords", str(path)).returncode == 0
    assert yaml.safe_load((tmp_path / "pw.yaml").read_text()) == first  # kept, not regenerated
    out = swarm_cli("deploy", "render", str(path), "--host", "room1", "--out", str(tmp_path / "out"))
    assert out.returncode == 0, out.stderr
    users = (tmp_path / "out" / "users-room1.txt").read_text()
    assert f"robot-r1:{first['robot-r1']}\n" in users and "robot-r3" not in users
    assert stat.S_IMODE((tmp_path / "out" / "users-room1.txt").stat().st_mode) == 0o600
    # room2's part alone renders room2, and holds nothing of room1's own principals
    part = swarm_cli("deploy", "passwords", str(path), "--host", "room2", "--out", str(tmp_path / "room2-pw.yaml"))
    assert part.returncode == 0, part.stderr
    room2 = yaml.safe_load((tmp_path / "room2-pw.yaml").read_text())
    assert "robot-r3" in room2 and "robot-r1" not in room2 and "operator-op" not in room2
    assert stat.S_IMODE((tmp_path / "room2-pw.yaml").stat().st_mode) == 0o600
    doc = yaml.safe_load(path.read_text())
    doc["security"]["passwords"] = "room2-pw.yaml"
    (tmp_path / "lab-room2.yaml").write_text(yaml.safe_dump(doc))
    ok = swarm_cli("deploy", "render", str(tmp_path / "lab-room2.yaml"), "--host", "room2", "--out",
                   str(tmp_path / "out2"))
    assert ok.returncode == 0, ok.stderr
    refused = swarm_cli("deploy", "render", str(tmp_path / "lab-room2.yaml"), "--host", "room1")
    assert refused.returncode == 1 and "router-room1: missing (this host needs its password" in refused.stderr


def test_bad_deployment_is_one_line_naming_the_field(tmp_path: Path) -> None:
    doc = yaml.safe_load(LAB.read_text())
    doc["robots"][2]["serial"] = 5
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    for argv in (["deploy", "check", str(path)], ["deploy", "render", str(path), "--host", "room1"],
                 ["certs", str(path), "--out", str(tmp_path / "c")], ["up", str(path), "--host", "room1"]):
        out = swarm_cli(*argv)
        assert out.returncode == 1, argv
        assert out.stderr == "DeploymentError: lab.yaml: robots[2].serial: expected a string, got 5\n", out.stderr


def test_check_lists_each_hosts_processes() -> None:
    out = swarm_cli("deploy", "check", str(LAB))
    assert out.returncode == 0, out.stderr
    assert "room2        router room2, navigator n1, robot r3, robot r4" in out.stdout


def test_up_with_a_file_needs_a_host() -> None:
    out = swarm_cli("up", str(LAB))
    assert out.returncode == 1 and "--host NAME" in out.stderr
    out = swarm_cli("up", "--host", "room1")
    assert out.returncode == 1 and "--host goes with a deployment file" in out.stderr


def test_certs_keep_the_ca_and_never_make_one_beside_a_foreign_ca_pem(tmp_path: Path) -> None:
    """The CA is kept across runs and never replaced; a folder with the CA's certificate but not its
    key (a device's) is refused: a new CA there would silently not be the one the routers trust."""
    path = copy_lab(tmp_path)
    certs = tmp_path / "lab-certs"
    assert swarm_cli("certs", str(path), "--out", str(certs)).returncode == 0
    ca = (certs / "ca.pem").read_bytes()
    again = swarm_cli("certs", str(path), "--out", str(certs))
    assert again.returncode == 0 and "kept the CA" in again.stdout and (certs / "ca.pem").read_bytes() == ca
    device = tmp_path / "device"
    device.mkdir(mode=0o700)
    (device / "ca.pem").write_bytes(ca)
    refused = swarm_cli("certs", str(path), "--out", str(device))
    assert refused.returncode == 1 and "without ca.key" in refused.stderr and refused.stderr.count("\n") == 1
    assert sorted(p.name for p in device.iterdir()) == ["ca.pem"]
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    refused = swarm_cli("certs", str(path), "--out", str(shared))
    assert refused.returncode == 1 and "others may write" in refused.stderr


def test_an_mtls_host_needs_only_the_ca_and_its_own_certificates(tmp_path: Path) -> None:
    doc = yaml.safe_load(LAB.read_text())
    doc["security"] = {"mode": "mtls", "certs": "certs"}
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(doc))
    made = swarm_cli("certs", str(path), "--out", str(tmp_path / "certs"))
    assert made.returncode == 0, made.stderr
    for name in ("robot-r1", "operator-op"):  # room1's: room2 never sees them
        (tmp_path / "certs" / f"{name}.pem").unlink()
        (tmp_path / "certs" / f"{name}.key").unlink()
    (tmp_path / "certs" / "ca.key").unlink()  # the CA's key stays with whoever made the certificates
    dep = load_deployment(path)
    assert missing_certs(dep, str(path), "room2") is None
    problem = missing_certs(dep, str(path), "room1")
    assert problem is not None and "no certificate for robot-r1, operator-op" in problem
    assert "by whoever holds ca.key" in problem  # not "run swarm certs here", which would need ca.key
