"""The `swarm up` the system tests share (router, sim, navigator, observer, 4 robots) and how to
ask it what it serves; the fixtures are in tests/system/conftest.py."""

from __future__ import annotations

from pathlib import Path

import zenoh

from swarm.core.keys import Keys
from swarm.core.testing import SwarmProcess, free_port, get_json, open_client

ROBOTS = ["r1", "r2", "r3", "r4"]
KEYS = Keys()


class Up:
    """A `swarm up` (router, sim, navigator, observer, 4 robots) and a client session to it."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        http = f"127.0.0.1:{free_port()}"
        self.proc = SwarmProcess(["up", "--listen", self.endpoint, "--log-dir", str(tmp / "logs"), "--http", http],
                                 tmp / "up.log")
        self.proc.http = http  # type: ignore[attr-defined]
        self.proc.token_file = tmp / "logs" / "page.token"  # type: ignore[attr-defined]
        self.session = open_client(self.endpoint)

    def close(self) -> None:
        self.session.close()
        self.proc.stop()
        print(f"===== swarm up\n{self.proc.output()[-6000:]}")
        for log in sorted((self.tmp / "logs").glob("*.log")):
            print(f"===== {log.name}\n{log.read_text()[-2000:]}")


def state(session: zenoh.Session) -> dict:
    replies = get_json(session, f"{KEYS.state()}?format=json")
    return replies[0] if replies else {}


def all_localized(session: zenoh.Session) -> bool:
    robots = state(session).get("robots", {})
    return all(r in robots and robots[r]["x"] is not None and not robots[r]["lost"] for r in ROBOTS)
