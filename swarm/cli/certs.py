"""``swarm certs FILE --out DIR``: a certificate authority and a certificate per principal.

Writes ``ca.pem`` (and ``ca.key``, the CA's private key: keep it off the devices) and, for every
principal of the deployment (routers, sims, navigators, observers, robots, operators),
``NAME.pem`` and ``NAME.key`` where NAME is ``role-id`` (``robot-r1``): the certificate's common
name, which the routers' access-control rules match. An existing CA in DIR is kept (new
certificates are signed by it); it is never replaced (move it away to make a new one), and a DIR
holding a CA certificate without its key is refused (certificates are issued only where ``ca.key``
is; elsewhere this used to make a new CA silently). Keys are written readable by their owner only,
in a folder of the user's that no one else may write (``swarm.core.files``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import threading
from pathlib import Path

from swarm.core.errors import ConfigError
from swarm.core.files import private_folder, write_file
from swarm.deploy.certs import Issued, deployment_certs, make_ca
from swarm.deploy.schema import load_deployment


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="DEPLOY.yaml", help="the deployment file")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="where to write them")
    p.add_argument("--days", type=int, default=825, help="validity of the device certificates (default: 825)")


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    dep = load_deployment(args.file)
    now = dt.datetime.now(dt.timezone.utc)
    private_folder(args.out)
    ca_key, ca_pem = args.out / "ca.key", args.out / "ca.pem"
    if ca_key.is_file() and ca_pem.is_file():
        ca = Issued(ca_key.read_bytes(), ca_pem.read_bytes())
        made = "kept the CA in"
    elif ca_pem.exists() or ca_key.exists():
        raise ConfigError(f"{args.out}: holds {'ca.pem' if ca_pem.exists() else 'ca.key'} without "
                          f"{'ca.key' if ca_pem.exists() else 'ca.pem'}: certificates are issued where the CA's key "
                          "is (run swarm certs there and copy each device its own files); a new CA here would not "
                          "be the one the routers trust")
    else:
        ca = make_ca(f"swarm CA ({dep.source})", now=now)
        write_file(ca_key, ca.key_pem, secret=True)
        write_file(ca_pem, ca.cert_pem, secret=False)
        made = "made a new CA in"
    issued = deployment_certs(dep, ca, now=now, days=args.days)
    for name, cert in issued.items():
        write_file(args.out / f"{name}.key", cert.key_pem, secret=True)
        write_file(args.out / f"{name}.pem", cert.cert_pem, secret=False)
    print(f"swarm certs: {made} {args.out}; {len(issued)} certificates: {', '.join(issued)}", flush=True)
