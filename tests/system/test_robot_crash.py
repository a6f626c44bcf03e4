"""System test: daemons started one by one; a robot killed with SIGKILL leaves `swarm ls` and is
marked lost in `swarm/state` within 3 s, while the others stay tracked."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable

import pytest

from swarm.cli.inspect_ls import alive
from swarm.core.keys import Keys
from swarm.core.testing import SwarmProcess, free_port, get_json, open_client, swarm_cli, wait_until

pytestmark = pytest.mark.system


def test_sigkilled_robot_is_lost_within_3s(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    z = ["--connect", endpoint]
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    try:
        spawn("sim", "--robots", "2", *z)
        spawn("navigator", "--id", "n1", *z)
        spawn("robot", "--id", "r1", *z, name="robot-r1")
        victim = spawn("robot", "--id", "r2", *z, name="robot-r2")
        keys = Keys()

        def robots() -> dict:
            replies = get_json(session, f"{keys.state()}?format=json")
            return replies[0]["robots"] if replies else {}

        def both_tracked() -> bool:
            r = robots()
            return all(rid in r and r[rid]["x"] is not None and not r[rid]["lost"] for rid in ("r1", "r2"))

        wait_until(both_tracked, 40.0, "r1 and r2 in swarm/state")
        victim.proc.send_signal(signal.SIGKILL)
        killed_at = time.monotonic()

        def gone_from_ls() -> bool:
            out = swarm_cli("ls", *z, "--timeout", "0.5")
            return out.returncode == 0 and "r2" not in out.stdout and "r1" in out.stdout

        wait_until(lambda: robots().get("r2", {}).get("lost"), 3.0, "r2 marked lost in swarm/state")
        wait_until(gone_from_ls, 3.0 - (time.monotonic() - killed_at), "r2 to leave `swarm ls`")
        assert time.monotonic() - killed_at < 3.0
        state = robots()
        assert state["r1"]["lost"] is False and state["r2"]["alive"] is False
        assert state["r2"]["age"] is not None  # its last pose is still served, with its age
    finally:
        session.close()


def test_daemons_exit_0_on_sigint(spawn: Callable[..., SwarmProcess]) -> None:
    """Ctrl-C (SIGINT) and SIGTERM both give a clean shutdown and exit 0."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    z = ["--connect", endpoint]
    router = spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    try:
        navigator = spawn("navigator", "--id", "n1", *z)
        robot = spawn("robot", "--id", "r1", *z, name="robot-r1")
        keys = Keys()
        wait_until(lambda: len(alive(session, keys, 1.0)) >= 3, 20.0, "router, navigator and robot alive")
        assert robot.stop(signal.SIGINT) == 0, robot.output()
        assert navigator.stop(signal.SIGINT) == 0, navigator.output()
    finally:
        session.close()
    assert router.stop(signal.SIGTERM) == 0, router.output()
