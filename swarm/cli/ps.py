"""``swarm ps``: what runs where in the whole swarm, with uptime, restarts and health, over zenoh.

    swarm ps [--json] [--timeout S] [--connect ENDPOINT]

Asks three things of the zenoh network: the liveliness tokens (``alive/{role}/{id}``), every
daemon's status queryable (``{role}/{id}/status``: robots, navigators, observers, sims, routers)
and every supervisor's (``host/{host}/status``: what each ``swarm up`` runs, its restarts, crash
loops and frozen children). Prints one line per daemon, sorted by host, role and id:

    HOST    ROLE       ID    PID    UPTIME  RESTARTS  DROPS  HEALTH      MODE
    room1   robot      r1    4242   1h02m   0         0      ok          auto

HEALTH: ``ok`` (token and status), ``frozen`` (its process runs but its lease expired: stopped or
hung), ``unresponsive`` (a token but no status answer in time), ``restarting`` (exited, its
supervisor restarts it after a backoff), ``crash-loop`` (left down by its supervisor), ``down``
(exited or stopped, not restarted), ``lost`` (known to nobody but a stale token or status).
DROPS: bad input it counted and dropped. Exit 0 when it could ask (even if nothing answered).
"""

from __future__ import annotations

import argparse
import threading
from dataclasses import dataclass, field
from typing import Any

import zenoh

from swarm.cli.inspect_ls import alive as alive_tokens
from swarm.cli.jsonout import dumps
from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.host_messages import HostStatus
from swarm.core.keys import Keys
from swarm.core.messages import Status
from swarm.core.schema import decode
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args

STATUS_KINDS = {"robot_status", "navigator_status", "observer_status", "sim_status", "router_status"}
ROLE_ORDER = {"host": 0, "router": 1, "sim": 2, "navigator": 3, "observer": 4, "robot": 5}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for answers (default: 2)")
    add_zenoh_arguments(p)


@dataclass
class Row:
    role: str
    id: str
    host: str = "?"
    pid: int = 0
    uptime: float | None = None
    restarts: int | None = None
    drops: int | None = None
    health: str = "lost"
    mode: str = ""
    notes: list[str] = field(default_factory=list)

    def as_map(self) -> dict[str, Any]:
        return {"host": self.host, "role": self.role, "id": self.id, "pid": self.pid or None,
                "uptime": None if self.uptime is None else round(self.uptime, 1), "restarts": self.restarts,
                "drops": self.drops, "health": self.health, "mode": self.mode, "notes": self.notes}


def rows_from(alive: set[tuple[str, str]], statuses: dict[tuple[str, str], Status],
              hosts: list[HostStatus]) -> list[Row]:
    """One row per daemon known to any source, with its health (pure; see the module docstring)."""
    rows: dict[tuple[str, str], Row] = {}

    def row(role: str, id_: str) -> Row:
        return rows.setdefault((role, id_), Row(role, id_))

    supervised: dict[tuple[str, str], tuple[str, Any]] = {}
    for h in hosts:
        r = row("host", h.host)
        r.host, r.pid, r.uptime, r.mode = h.host, h.pid, h.uptime, "supervising"
        r.health = "ok" if ("host", h.host) in alive else "unresponsive"
        for c in h.children:
            supervised[(c.role, c.id)] = (h.host, c)
    for who, st in statuses.items():
        r = row(*who)
        r.host = st.host or r.host
        r.pid, r.uptime, r.mode = st.pid, st.uptime, st.mode
        r.drops = int(st.counters.get("bad_input", 0))
    for who in alive:
        row(*who)
    for who, (host, c) in supervised.items():
        r = row(*who)
        r.host = host if r.host == "?" else r.host
        r.restarts = c.restarts
        if c.log_dropped:
            r.notes.append(f"{c.log_dropped} log lines dropped: its log {c.log} cannot be written (disk full?)")
        if not r.pid:
            r.pid = c.pid
        if r.uptime is None and c.uptime:
            r.uptime = c.uptime
    for who, r in rows.items():
        if r.role == "host":
            continue
        sup = supervised.get(who)
        state = sup[1].state if sup else None
        if sup and sup[1].frozen:
            r.health = "frozen"
            r.notes.append("process runs, zenoh lease expired (stopped or hung)")
        elif state == "failed":
            r.health = "crash-loop"
            r.notes.append(f"left down by its supervisor; log {sup[1].log}" if sup else "")
        elif state == "backoff":
            r.health = "restarting"
        elif who in alive and who in statuses:
            r.health = "ok"
        elif who in alive:
            r.health = "unresponsive"
            r.notes.append("a liveliness token but no status answer")
        elif state in ("exited", "stopped"):
            r.health = "down"
        elif state == "running":
            r.health = "starting" if who not in statuses else "ok"
        else:
            r.health = "lost"
        if sup and sup[1].last_exit not in (None, 0) and r.health != "ok":
            r.notes.append(f"last exit code {sup[1].last_exit}")
    return sorted(rows.values(), key=lambda r: (r.host, ROLE_ORDER.get(r.role, 9), r.role, r.id))


def gather(session: zenoh.Session, keys: Keys, timeout: float) -> tuple[
        set[tuple[str, str]], dict[tuple[str, str], Status], list[HostStatus], int]:
    """(alive tokens, daemons' statuses, supervisors' statuses, replies that failed to decode)."""
    alive = set(alive_tokens(session, keys, timeout))
    statuses: dict[tuple[str, str], Status] = {}
    hosts: list[HostStatus] = []
    bad = 0
    for r in session.get(f"{keys.prefix}/*/*/status", timeout=timeout):
        if r.ok is None:
            continue
        key = str(r.ok.key_expr)
        try:
            parsed = keys.parse(key)
            if parsed.kind == "host_status":
                hosts.append(decode(HostStatus, r.ok.payload.to_bytes(), key))
            elif parsed.kind in STATUS_KINDS:
                st = decode(Status, r.ok.payload.to_bytes(), key)
                role = parsed.kind.removesuffix("_status")
                statuses[(role, next(iter(parsed.ids.values())))] = st
        except (KeyExprError, SchemaError):
            bad += 1
    return alive, statuses, hosts, bad


def _duration(s: float | None) -> str:
    if s is None:
        return "-"
    s = int(s)
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    zopts = zenoh_options_from_args(args)
    keys = Keys(zopts.prefix)
    with open_session(zopts, "tool", retry_for=2.0) as session:
        alive, statuses, hosts, bad = gather(session, keys, args.timeout)
    rows = rows_from(alive, statuses, hosts)
    if args.json:
        for r in rows:
            print(dumps(r.as_map()))
        return
    print(f"{'HOST':<12} {'ROLE':<10} {'ID':<8} {'PID':>7} {'UPTIME':>8} {'RESTARTS':>8} {'DROPS':>6}  "
          f"{'HEALTH':<12} MODE")
    for r in rows:
        restarts = "-" if r.restarts is None else str(r.restarts)
        drops = "-" if r.drops is None else str(r.drops)
        note = f"  ({'; '.join(n for n in r.notes if n)})" if any(r.notes) else ""
        print(f"{r.host:<12} {r.role:<10} {r.id:<8} {r.pid or '-':>7} {_duration(r.uptime):>8} {restarts:>8} "
              f"{drops:>6}  {r.health:<12} {r.mode}{note}")
    if bad:
        print(f"({bad} status replies could not be read)")
