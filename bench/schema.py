"""The cost of validating messages: decode plus validate of a beacon-frame pose, and the navigator's poses per second.

    .venv/bin/python bench/schema.py [--n 20000] [--json]

Three ways to turn the same msgpack bytes (a ``PoseBeacon`` with its covariance, 197 bytes) into a
message, each timed in the same run:

- baseline: plain ``msgpack.unpackb`` (no validation at all);
- engine: ``swarm.core.schema.decode``, what every daemon calls (size cap, version, every field's
  declaration, cross-field checks);
- msgspec: ``msgspec.msgpack.Decoder`` on the same declarations, nothing around it (what the
  engine costs beyond msgspec: the version field, the size cap, the cross-field checks).

Per message it prints microseconds and the ratio to the baseline; then the navigator's
``apply_poses`` of one pose (decode, compose into G, update the swarm table, encode and put the global pose on a
real zenoh session with no peers) as poses per second, with the engine's decode, with msgspec's, and
with unvalidated decoding (``unpackb`` and the dataclass built from the map) as its baseline.
The wire bytes are the same whichever decodes them: encoding is not measured.

The engine was a hand-written type interpreter before msgspec was adopted; in the run that decided
it (on 2 loaded cores) it took 159.8 us per pose, x27.5 of ``msgpack.unpackb``, where msgspec took
x1.2; and the navigator handled 2218 poses/s with it, x0.50 of unvalidated decoding (x1.10 with
msgspec).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import time
from collections.abc import Callable
from typing import Any

import msgpack
import msgspec
import zenoh

import navigator.pose_intake as pose_intake
from navigator.config import NavigatorConfig
from navigator.daemon import NavigatorDaemon
from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon
from swarm.core.runtime import BadInput
from swarm.core.schema import Schema, decode, encode
from swarm.core.testing import loopback_config, open_config

T0 = 1_700_000_000_000_000_000
KEY = "swarm/robot/r1/pose/beacon"


def sample_pose(seq: int = 5) -> PoseBeacon:
    return PoseBeacon(t=T0 + seq, beacon="b1", x=1.0, y=2.0, theta=0.5, q=0.9, seq=seq, cov=[0.01] * 9, age=0.1,
                      rate=10.0)


def per_message(fn: Callable[[], Any], n: int) -> float:
    """Microseconds per call, best of 3 runs of ``n``."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - start)
    return best / n * 1e6


def unvalidated(cls: type[Schema], payload: bytes, key: str) -> Any:
    data = msgpack.unpackb(payload)
    return cls(**{f.name: data[f.name] for f in dataclasses.fields(cls) if f.name in data})  # type: ignore[arg-type]


def poses_per_second(session: zenoh.Session, decoder: Callable[[type[Schema], bytes, str], Any], n: int) -> float:
    """The navigator's apply_poses over ``n`` fresh poses of 4 robots, with ``decoder`` as its decode."""
    payloads = [(f"swarm/robot/r{i % 4}/pose/beacon", encode(sample_pose(i))) for i in range(n)]
    log = logging.getLogger("bench")
    daemon = NavigatorDaemon(session=session, config=NavigatorConfig(), keys=Keys(), bad_input=BadInput(log), log=log)
    saved = pose_intake.decode
    pose_intake.decode = decoder  # type: ignore[assignment]
    try:
        with daemon:
            for key, payload in payloads[:200]:  # publishers declared, caches warm
                daemon.apply_poses([(key, payload)])
            start = time.perf_counter()
            for key, payload in payloads[200:]:
                daemon.apply_poses([(key, payload)])
            elapsed = time.perf_counter() - start
    finally:
        pose_intake.decode = saved
    return (n - 200) / elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000, help="messages per timing (default 20000)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    payload = encode(sample_pose())
    mirror = msgspec.msgpack.Decoder(PoseBeacon)
    assert decode(PoseBeacon, payload, KEY) == sample_pose(), "the engine must decode what it encoded"
    assert mirror.decode(payload) == sample_pose()

    def with_msgspec(cls: type[Schema], data: bytes, key: str) -> Any:
        return mirror.decode(data)

    us = {
        "baseline": per_message(lambda: msgpack.unpackb(payload), args.n),
        "engine": per_message(lambda: decode(PoseBeacon, payload, KEY), args.n),
        "msgspec": per_message(lambda: mirror.decode(payload), args.n),
    }
    decoders: dict[str, Callable[[type[Schema], bytes, str], Any]] = {
        "baseline": unvalidated, "engine": decode, "msgspec": with_msgspec}
    rate = dict.fromkeys(decoders, 0.0)
    with open_config(loopback_config(mode="peer")) as session:
        for _ in range(3):  # interleaved, best of 3: the machine's load drifts during a run
            for name, decoder in decoders.items():
                rate[name] = max(rate[name], poses_per_second(session, decoder, args.n // 4))
    if args.json:
        print(json.dumps({"payload_bytes": len(payload), "us_per_message": us, "navigator_poses_per_s": rate}))
        return 0
    print(f"decode + validate of a PoseBeacon ({len(payload)} bytes), best of 3 x {args.n}")
    for name, value in us.items():
        print(f"  {name:9s} {value:8.2f} us   x{value / us['baseline']:.2f} of msgpack.unpackb")
    print(f"navigator apply_poses (one pose each), best of 3 x {args.n // 4 - 200} poses of 4 robots")
    for name, value in rate.items():
        print(f"  {name:9s} {value:8.0f} poses/s   x{value / rate['baseline']:.2f} of unvalidated decoding")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
