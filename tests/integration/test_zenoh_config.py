"""--zenoh-config: a daemon and a tool configured from JSON5 files instead of flags."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from swarm.core.testing import SwarmProcess, free_port, swarm_cli, wait_until


def test_router_and_tools_from_json5_files(spawn: Callable[..., SwarmProcess], tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router_conf = tmp_path / "router.json5"
    router_conf.write_text(f"""{{
      // a router on a test port, loopback only
      mode: "router",
      listen: {{ endpoints: ["{endpoint}"] }},
      scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
    }}""")
    client_conf = tmp_path / "client.json5"
    client_conf.write_text(f"""{{
      mode: "client",
      connect: {{ endpoints: ["{endpoint}"] }},
      scouting: {{ multicast: {{ enabled: false }} }},
    }}""")
    spawn("router", "--zenoh-config", str(router_conf), "--id", "fromfile")

    def listed() -> bool:
        out = swarm_cli("ls", "--zenoh-config", str(client_conf), "--timeout", "0.5")
        return out.returncode == 0 and "fromfile" in out.stdout

    wait_until(listed, 20.0, "the router configured from a file, seen by `swarm ls` configured from a file")


def test_bad_json5_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    out = swarm_cli("ls", "--zenoh-config", str(bad))
    assert out.returncode == 1
    assert out.stderr.count("\n") == 1 and "ConfigError" in out.stderr and str(bad) in out.stderr
