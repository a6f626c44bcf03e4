"""Benchmark of the page's login: requests per second with no login, a session cookie, a bearer
token, and the same over HTTPS, each as a ratio to no login over plain HTTP in the same run.

The observer page's server (``observer.web.server``) on loopback around a handler that answers a
small JSON document (what ``/state.json`` costs apart from the observer's own state), one client
on one keep-alive connection, ``--seconds`` per case.

    .venv/bin/python bench/page_login.py [--seconds 3] [--json]
"""

from __future__ import annotations

import argparse
import datetime as dt
import http.client
import json
import ssl
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from observer.web.auth import PageAuth
from observer.web.server import HttpServer, Request, Response, json_response, tls_context
from swarm.deploy.certs import issue, make_ca

TOKEN = "bench-token-" + "x" * 20


def handle(request: Request) -> Response:
    return json_response({"robots": [], "frames": 0, "path": request.path})


def connect(server: HttpServer, tls: ssl.SSLContext | None) -> http.client.HTTPConnection:
    """A client connection to the page: HTTPS trusting ``tls``'s CA, or plain HTTP."""
    if tls is not None:
        return http.client.HTTPSConnection("127.0.0.1", server.port, context=tls, timeout=5)
    return http.client.HTTPConnection("127.0.0.1", server.port, timeout=5)


def rate(server: HttpServer, seconds: float, headers: dict[str, str], tls: ssl.SSLContext | None) -> float:
    """Requests per second on one keep-alive connection."""
    conn = connect(server, tls)
    n, end = 0, time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            conn.request("GET", "/state.json", headers=headers)
            r = conn.getresponse()
            r.read()
            if r.status != 200:
                raise RuntimeError(f"the page answered {r.status}")
            n += 1
    finally:
        conn.close()
    return n / seconds


def login_cookie(server: HttpServer, tls: ssl.SSLContext | None) -> str:
    conn = connect(server, tls)
    try:
        conn.request("POST", "/login", body=json.dumps({"token": TOKEN}), headers={"Content-Type": "application/json"})
        r = conn.getresponse()
        r.read()
        return str(r.getheader("Set-Cookie", "")).split(";", 1)[0]
    finally:
        conn.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="per case (default 3)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-page-login-"))
    now = dt.datetime.now(dt.timezone.utc)
    ca = make_ca("bench", now=now)
    leaf = issue(ca, "observer-bench", names=["127.0.0.1"], now=now)
    (tmp / "page.pem").write_bytes(leaf.cert_pem)
    (tmp / "page.key").write_bytes(leaf.key_pem)
    (tmp / "ca.pem").write_bytes(ca.cert_pem)
    trust = ssl.create_default_context(cafile=str(tmp / "ca.pem"))
    rows: list[dict[str, Any]] = []
    for scheme in ("http", "https"):
        tls = tls_context(tmp / "page.pem", tmp / "page.key") if scheme == "https" else None
        client_tls = trust if scheme == "https" else None
        for login in ("none", "cookie", "bearer"):
            server = HttpServer(handle=handle, port=0, auth=None if login == "none" else PageAuth(token=TOKEN),
                                tls=tls)
            server.start()
            try:
                headers = {}
                if login == "cookie":
                    headers["Cookie"] = login_cookie(server, client_tls)
                elif login == "bearer":
                    headers["Authorization"] = f"Bearer {TOKEN}"
                rows.append({"scheme": scheme, "login": login, "rps": rate(server, args.seconds, headers, client_tls)})
            finally:
                server.close()
    base = rows[0]["rps"]
    print(f"the page's requests per second, one keep-alive client on loopback, {args.seconds:g} s per case")
    print(f"  {'scheme':<7} {'login':<8} {'requests/s':>11} {'ratio':>7}")
    for r in rows:
        print(f"  {r['scheme']:<7} {r['login']:<8} {r['rps']:>11,.0f} {r['rps'] / base:>6.2f}x")
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
