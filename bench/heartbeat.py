"""Benchmark of the motor heartbeat under load: does the robot's link keep its controller's watchdog fed?

Each robot's driver (``robot.serial_motors``) sends a motion frame every 50 ms; the controller's
watchdog stops the motors after 0.3 s without one. A starved driver thread stops a live robot.
For each load (``--busy``: 0 busy processes, the baseline of the same run, then the others) this
starts ``swarm up`` (4 robots wandering, serial controllers on loopback TCP), runs ``--seconds``,
and reads from the simulated controllers: watchdog trips, and the longest gap between two
commands (the watchdog's margin used, against its 300 ms); and from the drivers: their own
command time-outs and slow replies.

    .venv/bin/python bench/heartbeat.py [--seconds 30] [--busy 0,2,4] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm.core.keys import Keys
from swarm.core.messages import Status
from swarm.core.testing import SwarmProcess, free_port, get_one, open_client, wait_until

KEYS = Keys()
ROBOTS = ("r1", "r2", "r3", "r4")
WATCHDOG_MS = 300


def counters(session: Any) -> dict[str, dict[str, int]]:
    """The sim's and every robot's status counters ({} for one that did not answer)."""
    out: dict[str, dict[str, int]] = {}
    for role, id_ in [("sim", "sim"), *(("robot", r) for r in ROBOTS)]:
        st = get_one(session, Status, KEYS.status(role, id_), timeout=2.0)
        out[id_] = dict(st.counters) if st is not None and st.counters else {}
    return out


def run(busy: int, seconds: float) -> dict[str, Any]:
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
    tmp = Path(tempfile.mkdtemp(prefix="bench-heartbeat-"))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = SwarmProcess(["up", "--listen", endpoint, "--log-dir", str(tmp / "logs"), "--quiet", "--http", "off",
                       "--explorer", "none"], tmp / "up.log")
    session = open_client(endpoint, timeout=15.0)
    try:
        wait_until(lambda: all(counters(session).values()), 60.0, "every daemon's status")
        before = counters(session)
        time.sleep(seconds)  # the measurement window, not a synchronisation
        after = counters(session)
    finally:
        session.close()
        up.stop()
        for b in burners:
            b.kill()
            b.wait()
    sim0, sim1 = before["sim"], after["sim"]
    trips = sum(sim1.get(f"motor_{r}_watchdog_trips", 0) - sim0.get(f"motor_{r}_watchdog_trips", 0) for r in ROBOTS)
    gap = max(sim1.get(f"motor_{r}_max_gap_ms", 0) for r in ROBOTS)  # since start: includes the window
    timeouts = sum(after[r].get("motors_command_timeouts", 0) - before[r].get("motors_command_timeouts", 0)
                   for r in ROBOTS)
    slow = sum(after[r].get("motors_slow_replies", 0) - before[r].get("motors_slow_replies", 0) for r in ROBOTS)
    return {"busy": busy, "seconds": seconds, "watchdog_trips": trips, "max_gap_ms": gap,
            "driver_command_timeouts": timeouts, "slow_replies": slow}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="window per load (default 30)")
    ap.add_argument("--busy", default="0,2,4", help="busy processes beside it, comma-separated; 0 first (baseline)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    loads = sorted({int(x) for x in args.busy.split(",")} | {0})
    rows = [run(b, args.seconds) for b in loads]
    print(f"motor heartbeat under load: 4 robots wandering, {args.seconds:g} s per load, 2 CPUs; "
          f"the controllers' watchdog {WATCHDOG_MS} ms, the driver's period 50 ms")
    print(f"  {'busy':>4}  {'watchdog trips':>14}  {'longest gap':>11}  {'of watchdog':>11}  "
          f"{'gap / baseline':>14}  {'driver time-outs':>16}  {'slow replies':>12}")
    base = max(rows[0]["max_gap_ms"], 1)
    for r in rows:
        print(f"  {r['busy']:>4}  {r['watchdog_trips']:>14}  {r['max_gap_ms']:>8} ms  "
              f"{100 * r['max_gap_ms'] / WATCHDOG_MS:>10.0f}%  {r['max_gap_ms'] / base:>13.2f}x  "
              f"{r['driver_command_timeouts']:>16}  {r['slow_replies']:>12}")
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
