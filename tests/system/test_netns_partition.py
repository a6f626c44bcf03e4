"""Two hosts in network namespaces made by the test (`ip netns`, a veth pair), each running its
room of a deployment with `swarm up FILE --host NAME`; the link between them is cut and restored.

room1 (namespace A): its router, the sim, the navigator, robots r1 and r2. room2 (namespace B): its
router, linked to room1's, and robots r3 and r4 (whose camera frames and wheels come from the sim
over the link). Cut: the far robots are marked lost in the navigator's state while the near ones
stay fresh; restored: the far robots are back with fresh poses. Over the whole run, no pose is
served twice or out of order (per robot, `pose/global` capture times strictly increase, and each
robot's entry in `swarm/state` never goes back in time).

Needs root and `ip` (CI runs as root); elsewhere it is skipped and says why."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from swarm.core.testing import ROOT, SwarmProcess, wait_until
from swarm.sim.netlab import FAR, NEAR, NetLab

pytestmark = pytest.mark.system
LAB = NetLab(tag=f"{os.getpid() % 100000}", subnet="10.213.0")
WHY_NOT = LAB.why_not()
if WHY_NOT is not None:
    pytest.skip(f"network-namespace partition test not run: {WHY_NOT}", allow_module_level=True)


@pytest.fixture(scope="module")
def namespaces() -> Iterator[None]:
    with LAB.namespaces():
        yield


def in_ns(room: str, args: list[str], log: Path) -> SwarmProcess:
    """`swarm ...` run inside ``room``'s namespace, its output in ``log``."""
    return SwarmProcess(args, log, prefix=LAB.exec_in(room))


def state(room: str) -> dict[str, Any]:
    out = subprocess.run([*LAB.exec_in(room), sys.executable, "-m", "swarm", "get", "swarm/state",
                          "--connect", LAB.endpoint(room), "--timeout", "1"],
                         capture_output=True, text=True, timeout=20, cwd=ROOT)
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.strip()]
    if not lines:
        return {}
    doc = lines[0].get("value", lines[0])
    return doc.get("robots", {}) if isinstance(doc, dict) else {}


def fresh(robots: dict[str, Any], ids: tuple[str, ...]) -> bool:
    return all(r in robots and robots[r]["alive"] and not robots[r]["lost"] and robots[r]["age"] is not None
               and robots[r]["age"] < 1.0 for r in ids)


def test_link_cut_and_restored_far_robots_lost_then_back_no_pose_twice(namespaces: None, tmp_path: Path) -> None:
    lab = LAB.deployment(tmp_path)
    rooms = {r: in_ns(r, ["up", str(lab), "--host", r, "--log-dir", str(tmp_path / r), "--quiet"],
                      tmp_path / f"{r}.log") for r in ("room1", "room2")}
    echo = None
    history: list[dict[str, Any]] = []
    try:
        wait_until(lambda: fresh(state("room1"), (*NEAR, *FAR)), 90.0, "all four robots fresh in room1's state",
                   interval=0.5)
        echo = in_ns("room1", ["echo", "swarm/robot/*/pose/global", "--connect", LAB.endpoint("room1")],
                     tmp_path / "echo.log")

        def watch(pred: Any) -> Any:
            robots = state("room1")
            history.append(robots)
            return pred(robots)

        wait_until(lambda: watch(lambda r: fresh(r, (*NEAR, *FAR))), 20.0, "echo running, state whole", interval=0.3)
        LAB.set_link(False)
        cut_at = time.monotonic()
        wait_until(lambda: watch(lambda r: all(r.get(f, {}).get("lost") or not r.get(f, {}).get("alive")
                                               for f in FAR) and fresh(r, NEAR)),
                   20.0, "the far robots marked lost, the near ones fresh", interval=0.3)
        lost_after = time.monotonic() - cut_at
        LAB.set_link(True)
        restored_at = time.monotonic()
        wait_until(lambda: watch(lambda r: fresh(r, (*NEAR, *FAR))), 40.0, "the far robots back", interval=0.3)
        back_after = time.monotonic() - restored_at
        print(f"link cut: far robots lost after {lost_after:.1f} s; restored: back after {back_after:.1f} s")
    finally:
        if echo is not None:
            echo.stop(timeout=20.0)
        codes = {r: p.stop(timeout=20.0) for r, p in rooms.items()}
        for r in rooms:
            print(f"===== {r}\n{(tmp_path / f'{r}.log').read_text()[-3000:]}")
    assert codes == {"room1": 0, "room2": 0}, codes
    # no pose served twice or out of order
    last: dict[str, int] = {}
    count = 0
    for line in (tmp_path / "echo.log").read_text().splitlines():
        if not line.startswith("{"):
            continue
        doc = json.loads(line)
        rid = doc["key"].split("/")[2]
        t = int(doc["value"]["t"])
        assert t > last.get(rid, 0), f"{rid}: pose at t={t} after t={last.get(rid)} (duplicate or reordered)"
        last[rid] = t
        count += 1
    assert count > 30 and set(last) == {*NEAR, *FAR}
    seen: dict[str, int] = {}
    for robots in history:
        for rid, r in robots.items():
            if r.get("t") is not None:
                assert r["t"] >= seen.get(rid, 0), f"{rid}: swarm/state went back in time"
                seen[rid] = r["t"]
