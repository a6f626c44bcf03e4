"""A two-room lab across Linux network namespaces, for partition tests and benchmarks.

    lab = NetLab(tag="1234", subnet="10.213.0")
    why = lab.why_not()                 # None, or why this machine cannot (not root, no `ip`)
    with lab.namespaces():              # two namespaces joined by a veth pair; removed on exit
        path = lab.deployment(tmp)      # room1: router, sim, navigator, r1 r2; room2: router, r3 r4
        cmd = [*lab.exec_in("room1"), sys.executable, "-m", "swarm", "up", str(path), "--host", "room1"]
        lab.set_link(False)             # cut the link (room2's end down); True restores it

Room2's robots get their camera frames and wheels from room1's sim over the link, so a cut makes
them lost from the navigator's side while room1's robots stay fresh.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

ROOMS = ("room1", "room2")
NEAR, FAR = ("r1", "r2"), ("r3", "r4")  # robots in room1 (with the sim and navigator), in room2


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=10)


class NetLab:
    def __init__(self, *, tag: str, subnet: str, prefix: str = "sw") -> None:
        self.ns = {"room1": f"{prefix}a{tag}", "room2": f"{prefix}b{tag}"}
        self.veth = {"room1": f"{prefix}va{tag}", "room2": f"{prefix}vb{tag}"}  # at most 15 characters
        self.addr = {"room1": f"{subnet}.1", "room2": f"{subnet}.2"}
        self.probe = f"{prefix}p{tag}"

    def endpoint(self, room: str) -> str:
        return f"tcp/{self.addr[room]}:7447"

    def exec_in(self, room: str) -> list[str]:
        """The command prefix that runs a program inside ``room``'s namespace."""
        return ["ip", "netns", "exec", self.ns[room]]

    def why_not(self) -> str | None:
        """None if this machine lets us make network namespaces, else why not."""
        if shutil.which("ip") is None:
            return "no `ip` command (iproute2)"
        if os.geteuid() != 0:
            return "needs root to make network namespaces (CI runs as root)"
        try:
            sh("ip", "netns", "add", self.probe)
            sh("ip", "netns", "del", self.probe)
        except (subprocess.CalledProcessError, OSError) as exc:
            return f"`ip netns add` failed: {getattr(exc, 'stderr', '') or exc}".strip()
        return None

    @contextmanager
    def namespaces(self) -> Iterator[None]:
        """Both namespaces with loopback up and the veth link between them; deleted on exit."""
        try:
            for room in ROOMS:
                sh("ip", "netns", "add", self.ns[room])
                sh("ip", "-n", self.ns[room], "link", "set", "lo", "up")
            sh("ip", "link", "add", self.veth["room1"], "netns", self.ns["room1"], "type", "veth", "peer", "name",
               self.veth["room2"], "netns", self.ns["room2"])
            for room in ROOMS:
                sh("ip", "-n", self.ns[room], "addr", "add", f"{self.addr[room]}/24", "dev", self.veth[room])
                sh("ip", "-n", self.ns[room], "link", "set", self.veth[room], "up")
            yield
        finally:
            for room in ROOMS:
                subprocess.run(["ip", "netns", "del", self.ns[room]], capture_output=True, timeout=10)

    def set_link(self, up: bool) -> None:
        """Restore (True) or cut (False) the link, at room2's end."""
        sh("ip", "-n", self.ns["room2"], "link", "set", self.veth["room2"], "up" if up else "down")

    def deployment(self, folder: Path) -> Path:
        """The lab's deployment file (security off) in ``folder``."""
        doc: dict[str, Any] = {
            "prefix": "swarm", "security": {"mode": "off"},
            "hosts": [{"name": r, "address": self.addr[r]} for r in ROOMS],
            "routers": [{"id": "room1", "host": "room1", "listen": [self.endpoint("room1")]},
                        {"id": "room2", "host": "room2", "listen": [self.endpoint("room2")], "links": ["room1"]}],
            "sims": [{"id": "sim", "host": "room1", "router": "room1"}],
            "navigators": [{"id": "n1", "host": "room1", "router": "room1", "beacon_id": "b1"}],
            "robots": [{"id": r, "host": "room1" if r in NEAR else "room2",
                        "router": "room1" if r in NEAR else "room2", "camera": "sim", "serial": "sim"}
                       for r in (*NEAR, *FAR)],
            "operators": [{"id": "op", "host": "room1", "router": "room1"}],
        }
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "netns-lab.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
        return path
