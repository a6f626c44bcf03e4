"""``swarm deploy``: check a deployment file and render what runs on each host.

    swarm deploy check FILE                       validate the file; one line per host and what runs there
    swarm deploy render FILE --host NAME [--out DIR]
                                                  write the zenoh JSON5 config of every process of that host
                                                  (routers: listen, links, authentication, access control;
                                                  clients: their router, credentials or certificates), and
                                                  print the command lines `swarm up FILE --host NAME` runs
    swarm deploy passwords FILE [--out PATH]      write a random password for every principal (mode password)

The schema of the file is in docs/deployment.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import threading
from pathlib import Path

import yaml

from observer.web.guard import is_loopback
from swarm.core.errors import DeploymentError
from swarm.core.files import private_folder, write_file
from swarm.deploy.model import Deployment, principal
from swarm.deploy.render import HostPlan, render_host
from swarm.deploy.schema import load_deployment
from swarm.deploy.secrets import generate_passwords, host_principals, host_secrets, parse_passwords


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="deploy_command", metavar="SUBCOMMAND")
    sub.required = True
    check = sub.add_parser("check", help="validate a deployment file")
    check.add_argument("file", metavar="DEPLOY.yaml")
    check.set_defaults(_deploy_main=_check)
    render = sub.add_parser("render", help="write the zenoh configs of one host's processes")
    render.add_argument("file", metavar="DEPLOY.yaml")
    render.add_argument("--host", required=True, help="the host, a name from the file's hosts")
    render.add_argument("--out", type=Path, default=None, help="output folder (default: ./rendered-HOST)")
    render.set_defaults(_deploy_main=_render)
    pw = sub.add_parser("passwords", help="write random passwords for every principal, or one host's part of them")
    pw.add_argument("file", metavar="DEPLOY.yaml")
    pw.add_argument("--out", type=Path, default=None,
                    help="passwords file (default: the file's security.passwords)")
    pw.add_argument("--host", default=None,
                    help="write to --out only what this host needs (its own principals' passwords and those of "
                         "who connects to its routers), taken from the full file: the file to copy to that host")
    pw.set_defaults(_deploy_main=_passwords)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    args._deploy_main(args)


def load_passwords(dep: Deployment, host: str) -> dict[str, str] | None:
    """The passwords ``host`` needs (mode password: ``host_secrets``), read from security.passwords
    (the full file, or only that host's part); None otherwise."""
    if dep.security.mode != "password":
        return None
    path = dep.security.passwords
    assert path is not None  # the schema requires it in mode password
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise DeploymentError(f"{dep.source}: security.passwords {path}: cannot read ({exc.strerror}); "
                              f"`swarm deploy passwords {dep.source}` writes one") from None
    except yaml.YAMLError as exc:
        raise DeploymentError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return parse_passwords(doc, path.name, host_secrets(dep, host))


def missing_certs(dep: Deployment, path: str, host: str) -> str | None:
    """What ``host`` lacks of its certificates, else None: in mode mtls the CA's and its own
    principals' (a router verifies its peers by the CA, not by their certificates); in mode password
    over tls/ the CA's, and its routers' and HTTPS pages' own."""
    certs = dep.security.certs
    if dep.security.mode == "off" or certs is None:
        return None
    if dep.security.mode == "mtls":
        needed = ["ca", *host_principals(dep, host)]
    else:
        needed = ["ca", *(principal("router", r.id) for r in dep.routers
                          if r.host == host and any(e.proto == "tls" for e in r.listen)),
                  *(principal("observer", o.id) for o in dep.observers
                    if o.host == host and o.http and not is_loopback(o.http.rsplit(":", 1)[0]))]
    missing = [n for n in needed if not (certs / f"{n}.pem").is_file()]
    if not missing:
        return None
    return (f"{dep.source}: security.certs {certs}: no certificate for {', '.join(missing)}; "
            f"copy them here from where `swarm certs {path} --out DIR` made them (by whoever holds ca.key; "
            f"this host needs only ca.pem and its own principals' .pem and .key)")


def write_plan(plan: HostPlan, out: Path) -> None:
    """Write a host plan's files in ``out`` (secrets readable by their owner only)."""
    private_folder(out)  # its configs name the host's secrets: a folder no one else may write
    for f in plan.files:
        write_file(out / f.name, f.text, secret=f.secret)


def plan_for(path: str, host: str, out: Path, *, need_certs: bool = True) -> tuple[Deployment, HostPlan]:
    dep = load_deployment(path)
    problem = missing_certs(dep, path, host)
    if problem and need_certs:
        raise DeploymentError(problem)
    if problem:
        print(f"swarm deploy: warning: {problem}", file=sys.stderr)
    return dep, render_host(dep, host, out=out, passwords=load_passwords(dep, host))


def _check(args: argparse.Namespace) -> None:
    dep = load_deployment(args.file)
    for h in dep.hosts:
        plan = render_host(dep, h.name, out=Path("."), passwords={n: "x" * 8 for n in dep.principals()})
        print(f"{h.name:<12} {', '.join(p.name for p in plan.processes) or '(nothing)'}")
    print(f"{args.file}: ok ({len(dep.principals())} principals, security {dep.security.mode})")


def _render(args: argparse.Namespace) -> None:
    out = args.out or Path(f"rendered-{args.host}")
    _, plan = plan_for(args.file, args.host, out, need_certs=False)
    write_plan(plan, out)
    for f in plan.files:
        print(f"wrote {out / f.name}")
    for p in plan.processes:
        print(f"{p.name}: swarm {' '.join(shlex.quote(a) for a in p.args)}")


def _passwords(args: argparse.Namespace) -> None:
    dep = load_deployment(args.file)
    if args.host is not None:
        _host_passwords(dep, args.host, args.out)
        return
    out = args.out or dep.security.passwords
    if out is None:
        raise DeploymentError(f"{args.file}: no security.passwords in the file; give --out")
    existing: dict[str, str] = {}
    if out.exists():
        doc = yaml.safe_load(out.read_text()) or {}
        existing = {k: v for k, v in doc.items() if isinstance(v, str)} if isinstance(doc, dict) else {}
    pw = generate_passwords(dep.principals(), existing)
    text = f"# passwords of the principals of {dep.source}: keep this file secret\n"
    write_file(out, text + yaml.safe_dump(pw, sort_keys=False), secret=True)
    print(f"wrote {out}: {len(pw) - len(existing)} new, {len(existing)} kept", file=sys.stderr)


def _host_passwords(dep: Deployment, host: str, out: Path | None) -> None:
    """Write host ``host``'s part of the full passwords file to ``out``."""
    dep.host(host)  # a name not in the file fails here
    if out is None or (dep.security.passwords is not None and out.resolve() == dep.security.passwords.resolve()):
        raise DeploymentError("--host H writes that host's part of the passwords: give --out FILE (not the full file)")
    full = load_passwords(dep, host)
    if full is None:
        raise DeploymentError(f"{dep.source}: security mode {dep.security.mode} has no passwords")
    part = {n: full[n] for n in host_secrets(dep, host)}
    text = f"# the passwords host {host} needs, from {dep.source}: keep this file secret\n"
    write_file(out, text + yaml.safe_dump(part, sort_keys=False), secret=True)
    print(f"wrote {out}: {len(part)} of {len(dep.principals())} principals' passwords "
          f"({len(host_principals(dep, host))} run on {host})", file=sys.stderr)
