"""``swarm foxglove [KEYEXPR ...]``: the running swarm live in the Foxglove app, over its WebSocket.

    swarm foxglove                                  # everything under swarm/**, on ws://127.0.0.1:8765
    swarm foxglove 'swarm/robot/**' 'swarm/sim/truth/*' --port 8766

In Foxglove: Open connection > Foxglove WebSocket > ws://127.0.0.1:8765. Every key is a topic,
with the same JSON schemas and images as a `swarm record` file (plot
/swarm/robot/r1/pose/global.x, watch /swarm/sim/camera/r1). It listens on loopback by default;
on any other address it needs the deployment's TLS certificate and key (--tls-cert, --tls-key:
`swarm certs` makes them), and reaches zenoh with the deployment's own credentials
(--zenoh-config), like every other tool.
"""

from __future__ import annotations

import argparse
import ipaddress
import sys
import threading
from pathlib import Path

import foxglove

from swarm.core.errors import ConfigError
from swarm.core.keys import Keys
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args
from swarm.recording.channels import IMAGE_MODES
from swarm.recording.foxglove_bridge import MAX_CHANNELS, FoxgloveBridge


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("keyexprs", nargs="*", metavar="KEYEXPR",
                   help="key expressions to show (default: everything under the prefix, e.g. swarm/**)")
    p.add_argument("--host", default="127.0.0.1", help="address the WebSocket listens on (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="its port (default: 8765, Foxglove's)")
    p.add_argument("--tls-cert", metavar="CERT.pem", help="TLS certificate (needed beyond loopback)")
    p.add_argument("--tls-key", metavar="KEY.pem", help="its private key")
    p.add_argument("--images", choices=IMAGE_MODES, default="raw",
                   help="camera frames as foxglove.RawImage (default) or lossless PNG CompressedImage")
    add_zenoh_arguments(p)


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    if not 0 < args.port < 65536:
        raise ConfigError(f"--port must be 1..65535, got {args.port}")
    if (args.tls_cert is None) != (args.tls_key is None):
        raise ConfigError("--tls-cert and --tls-key go together")
    if not _loopback(args.host) and args.tls_cert is None:
        raise ConfigError(f"--host {args.host} is beyond loopback: give the deployment's --tls-cert and --tls-key "
                          "(anyone on the network could read the swarm otherwise)")
    tls: dict[str, bytes] = {}
    for name in ("tls_cert", "tls_key"):
        path = getattr(args, name)
        if path is not None:
            try:
                tls[name] = Path(path).read_bytes()
            except OSError as exc:
                raise ConfigError(f"--{name.replace('_', '-')} {path}: {exc.strerror}") from None
    zopts = zenoh_options_from_args(args)
    keyexprs = list(args.keyexprs) or [f"{Keys(zopts.prefix).prefix}/**"]
    context = foxglove.Context()
    bridge = FoxgloveBridge(Keys(zopts.prefix), context, images=args.images)
    try:
        server = foxglove.start_server(name="swarm", host=args.host, port=args.port, context=context,
                                       tls_cert=tls.get("tls_cert"), tls_key=tls.get("tls_key"))
    except Exception as exc:  # the SDK raises its own error types for a port in use or a bad certificate
        raise ConfigError(f"cannot serve Foxglove's WebSocket on {args.host}:{args.port}: {exc}") from None
    scheme = "wss" if tls else "ws"
    print(f"Foxglove WebSocket on {scheme}://{args.host}:{server.port} (Open connection > Foxglove WebSocket); "
          f"showing {' '.join(keyexprs)}", file=sys.stderr, flush=True)
    try:
        with open_session(zopts, "tool", retry_for=2.0) as session:
            subs = [session.declare_subscriber(k, bridge.on_sample) for k in keyexprs]
            try:
                bridge.run(stop)
            finally:
                for sub in subs:
                    sub.undeclare()
    finally:
        bridge.close()
        server.stop()
    c = bridge.counts
    print(f"bridged {c.logged} of {c.samples} samples on {len(c.channels)} keys ({c.skipped} with no JSON form, "
          f"{c.dropped} dropped, {c.refused_keys} on keys beyond {MAX_CHANNELS})", file=sys.stderr)
