"""The test tiers' fixtures. The helpers themselves (free ports, ``wait_until``, real ``swarm``
processes, zenoh sessions, sample recorders) live in ``swarm.core.testing``, shared with the benches;
the names re-exported here are for modules that still import them from ``tests.conftest``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from swarm.core.testing import (  # noqa: F401 - re-exported
    ROOT,
    SwarmProcess,
    client_config,
    free_port,
    get_json,
    open_client,
    swarm_cli,
    wait_until,
)


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Callable[..., SwarmProcess]]:
    """Start `swarm ...` processes; all are stopped (SIGTERM) and their logs printed at teardown."""
    procs: list[SwarmProcess] = []

    def start(*args: str, name: str | None = None) -> SwarmProcess:
        label = name or args[0]
        p = SwarmProcess(list(args), tmp_path / f"{len(procs):02d}-{label}.log")
        procs.append(p)
        return p

    yield start
    for p in reversed(procs):
        p.stop()
    for p in procs:
        print(f"===== swarm {' '.join(p.args)} (exit {p.proc.returncode})\n{p.output()[-4000:]}")
