"""``swarm certs FILE --out DIR``: a certificate authority and a certificate per principal.

Writes ``ca.pem`` (and ``ca.key``, the CA's private key: keep it off the devices) and, for every
principal of the deployment (routers, sims, navigators, observers, robots, operators),
``NAME.pem`` and ``NAME.key`` where NAME is ``role-id`` (``robot-r1``): the certificate's common
name, which the routers' access-control rules match. An existing CA in DIR is kept (new
certificates are signed by it) unless ``--new-ca``. Keys are written readable by their owner only.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import threading
from pathlib import Path

from swarm.deploy.certs import Issued, deployment_certs, make_ca
from swarm.deploy.schema import load_deployment


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="DEPLOY.yaml", help="the deployment file")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="where to write them")
    p.add_argument("--days", type=int, default=825, help="validity of the device certificates (default: 825)")
    p.add_argument("--new-ca", action="store_true", help="make a new CA even if DIR has one")


def _write(path: Path, data: bytes, secret: bool) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if secret else 0o644)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    dep = load_deployment(args.file)
    now = dt.datetime.now(dt.timezone.utc)
    args.out.mkdir(parents=True, exist_ok=True)
    ca_key, ca_pem = args.out / "ca.key", args.out / "ca.pem"
    if ca_key.is_file() and ca_pem.is_file() and not args.new_ca:
        ca = Issued(ca_key.read_bytes(), ca_pem.read_bytes())
        made = "kept the CA in"
    else:
        ca = make_ca(f"swarm CA ({dep.source})", now=now)
        _write(ca_key, ca.key_pem, True)
        _write(ca_pem, ca.cert_pem, False)
        made = "made a new CA in"
    issued = deployment_certs(dep, ca, now=now, days=args.days)
    for name, cert in issued.items():
        _write(args.out / f"{name}.key", cert.key_pem, True)
        _write(args.out / f"{name}.pem", cert.cert_pem, False)
    print(f"swarm certs: {made} {args.out}; {len(issued)} certificates: {', '.join(issued)}", flush=True)
