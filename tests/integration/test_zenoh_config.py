"""--zenoh-config: a daemon and a tool configured from JSON5 files instead of flags."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from swarm.core.session import max_message_bytes
from swarm.core.testing import ROOT, SwarmProcess, free_port, open_client, swarm_cli, wait_until
from swarm.deploy.render import render_host
from swarm.deploy.schema import load_deployment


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


def test_a_64_mib_put_is_refused_at_the_router_and_the_link_stays(spawn: Callable[..., SwarmProcess]) -> None:
    """zenoh accepts messages of up to 1 GiB by default: 64 MiB payloads reached the observer's
    callback before its schema looked at the size. A `swarm router` now drops what is larger than
    any role receives (8 MiB), and the sender's link stays up for its next put."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    sender, receiver = open_client(endpoint), open_client(endpoint)
    got: list[tuple[str, int]] = []
    sub = receiver.declare_subscriber("swarm/probe/**", lambda s: got.append((str(s.key_expr), len(s.payload))))
    try:
        wait_until(lambda: (sender.put("swarm/probe/hello", b"x"), bool(got))[1], 10.0, "the subscriber connected")
        sender.put("swarm/probe/huge", b"\0" * (64 << 20))
        sender.put("swarm/probe/after", b"y" * 1000)
        wait_until(lambda: ("swarm/probe/after", 1000) in got, 10.0, "the put after the huge one")
        assert all(key != "swarm/probe/huge" for key, _ in got)
        assert max_message_bytes("router") < 64 << 20 <= 1 << 30
    finally:
        sub.undeclare()
        sender.close()
        receiver.close()


def test_rendered_configs_cap_the_message_size_per_role() -> None:
    dep = load_deployment(str(ROOT / "deploy" / "examples" / "lab.yaml"))
    plan = render_host(dep, "room1", out=Path("."), passwords=None)
    sizes = {f.name: json.loads(f.text.split("\n", 1)[1])["transport"]["link"]["rx"]["max_message_size"]
             for f in plan.files if f.name.endswith(".json5")}
    assert sizes and all(size == max_message_bytes(name.split("-")[0]) for name, size in sizes.items()), sizes
