"""``swarm up FILE --host NAME``: a deployment's daemons on this host, supervised.

Renders the host's plan (swarm.deploy.render) into LOG_DIR/config, starts its routers and waits
until they listen, then everything else (clients retry while a remote router starts), and
supervises them all (swarm.core.supervisor: restart with backoff, a log per daemon, crash loops
reported). SIGTERM or Ctrl-C stops them in order, routers last.
"""

from __future__ import annotations

import argparse
import shutil
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

from swarm.cli.deploy import plan_for, write_plan
from swarm.cli.supervision import report_on_zenoh, shut_down, supervise
from swarm.core.errors import SupervisionError
from swarm.core.session import ZenohOptions
from swarm.core.supervisor import ChildSpec, Supervisor
from swarm.deploy.model import Deployment, principal
from swarm.deploy.render import HostPlan


def child_specs(plan: HostPlan) -> list[ChildSpec]:
    base = [sys.executable, "-m", "swarm"]
    return [ChildSpec(p.name, [*base, *p.args], is_router=p.is_router, stop_wave=p.stop_wave, role=p.role, id=p.id)
            for p in plan.processes]


def wait_listening(dep: Deployment, plan: HostPlan, sup: Supervisor, timeout: float) -> None:
    """Until every local router accepts TCP connections on its endpoints (TLS runs over TCP)."""
    deadline = time.monotonic() + timeout
    for e in plan.router_endpoints(dep):
        host = "127.0.0.1" if e.wildcard else e.host.strip("[]")
        while True:
            sup.poll()
            dead = [c for c in sup.children if c.spec.is_router and c.state != "running"]
            if dead:
                log = dead[0].log_path
                tail = log.read_text().strip().splitlines()[-1:] if log.exists() else []
                raise SupervisionError(f"{dead[0].spec.name} exited at start: {tail[0] if tail else '(no output)'}")
            try:
                with socket.create_connection((host, e.port), timeout=0.2):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise SupervisionError(f"a router did not listen on {e} within {timeout:.0f} s") from None
                time.sleep(0.05)


def run_deployment(args: argparse.Namespace, stop: threading.Event) -> None:
    made = args.log_dir is None  # a folder of our own: a refused start leaves nothing behind
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix=time.strftime(f"swarm-{args.host}-%Y%m%d-%H%M%S-")))
    config_dir = log_dir / "config"
    try:
        dep, plan = plan_for(args.deployment, args.host, config_dir)
        if not plan.processes:
            raise SupervisionError(f"{dep.source}: nothing runs on host {args.host}")
    except BaseException:
        if made:
            shutil.rmtree(log_dir, ignore_errors=True)
        raise
    write_plan(plan, config_dir)
    sup = Supervisor(child_specs(plan), log_dir=log_dir, restart=args.restart,
                     console=None if args.quiet else sys.stdout, host=args.host)
    reporter = None
    try:
        for child in sup.children:
            if child.spec.is_router:
                sup.start(child)
        wait_listening(dep, plan, sup, 15.0)
        for child in sup.children:
            if not child.spec.is_router:
                sup.start(child)
        host_conf = config_dir / f"{principal('host', args.host)}.json5"
        if host_conf.is_file():  # host/{host}/status and frozen-child reports, for swarm ps
            reporter = report_on_zenoh(sup, ZenohOptions(config_file=str(host_conf), prefix=dep.prefix), args.host)
        ops = [o for o in dep.operators if o.host == args.host]
        look = (f"swarm ls --zenoh-config {config_dir / (principal('operator', ops[0].id) + '.json5')}"
                if ops else "(no operator on this host: see `swarm deploy render`)")
        print(f"""swarm up: {dep.source} on {args.host}, security {dep.security.mode}: {len(sup.children)} daemons \
({', '.join(c.spec.name for c in sup.children)})
  logs:    {log_dir}
  configs: {config_dir}
  look:    {look}
  stop:    Ctrl-C""", flush=True)
        supervise(sup, reporter, stop)
    finally:
        shut_down(sup, reporter, log_dir)
