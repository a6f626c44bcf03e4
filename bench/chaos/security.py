"""The cost of security: a router and two clients from a rendered deployment, security off and mTLS
with access control (``swarm certs``), measured in alternating rounds: one-way latency of 64 B puts
at about 1 kHz and throughput of 64 B puts (``CongestionControl.BLOCK``, every sample counted)."""

from __future__ import annotations

import json
import subprocess
import time
from contextlib import suppress
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zenoh

from bench.chaos.common import POLL, say
from swarm.core.errors import BenchError, WaitTimeout
from swarm.core.testing import ROOT, SwarmProcess, free_port, listening, open_config, swarm_command, wait_until


def security_deployment(tmp: Path, mode: str, port: int) -> Path:
    proto = "tls" if mode == "mtls" else "tcp"
    doc: dict[str, Any] = {
        "security": {"mode": mode, "certs": "certs"} if mode == "mtls" else {"mode": "off"},
        "hosts": [{"name": "bench", "address": "127.0.0.1"}],
        "routers": [{"id": "main", "host": "bench", "listen": [f"{proto}/127.0.0.1:{port}"]}],
        # the receiver: a robot on real hardware (rendered, never run), which reads its own commands
        "robots": [{"id": "rbench", "host": "bench", "router": "main", "camera": "0", "serial": "/dev/ttyUSB0"}],
        "operators": [{"id": "op", "host": "bench", "router": "main"}],
    }
    folder = tmp / mode
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bench.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def run_cli(*args: str) -> None:
    out = subprocess.run(swarm_command(*args), capture_output=True, text=True, timeout=60, cwd=ROOT,
                         stdin=subprocess.DEVNULL)
    if out.returncode != 0:
        raise BenchError(f"swarm {' '.join(args)}: {out.stderr.strip()}")


def read_conf(path: Path) -> dict[str, Any]:
    return dict(json.loads(path.read_text().split("\n", 1)[1]))  # drop the comment line


class SecuredPair:
    """A router (``swarm router`` from the rendered config) and two clients: the operator, which
    may put on ``robot/*/cmd``, and robot rbench, which subscribes to its own."""

    KEY = "swarm/robot/rbench/cmd"

    def __init__(self, mode: str, tmp: Path) -> None:
        self.mode = mode
        self.port = free_port()
        path = security_deployment(tmp, mode, self.port)
        if mode == "mtls":
            run_cli("certs", str(path), "--out", str(path.parent / "certs"))
        rendered = path.parent / "rendered"
        run_cli("deploy", "render", str(path), "--host", "bench", "--out", str(rendered))
        self.router = SwarmProcess(["router", "--id", "main", "--zenoh-config", str(rendered / "router-main.json5")],
                                   path.parent / "router.log", new_session=True)
        self.sender: zenoh.Session | None = None
        self.receiver: zenoh.Session | None = None
        wait_until(lambda: listening(self.port) or self.router.proc.poll() is not None, 30.0, f"the {mode} router",
                   POLL)
        if self.router.proc.poll() is not None:
            raise BenchError(f"the {mode} router exited: {self.router.output()[-2000:]}")
        self.sender = open_config(read_conf(rendered / "operator-op.json5"), timeout=15.0)
        self.receiver = open_config(read_conf(rendered / "robot-rbench.json5"), timeout=15.0)
        self.latencies: list[float] = []
        self.count = 0
        self.last_at = 0.0
        self.recording = "none"
        self.receiver.declare_subscriber(self.KEY, self._on)
        self.pub = self.sender.declare_publisher(self.KEY, congestion_control=zenoh.CongestionControl.BLOCK)

    def _on(self, s: zenoh.Sample) -> None:
        now = time.perf_counter_ns()
        if self.recording == "latency":
            sent = int.from_bytes(s.payload.to_bytes()[:8], "little")
            self.latencies.append((now - sent) * 1e-6)
        else:
            self.count += 1  # one callback at a time per subscriber: no lock needed
            self.last_at = now * 1e-9

    def latency(self, seconds: float) -> list[float]:
        """One-way latency (ms) of 64 B puts at about 1 kHz, sender and receiver in this process."""
        self.latencies = []
        self.recording = "latency"
        wait_until(lambda: self._probe(), 10.0, f"a put through the {self.mode} router", POLL)  # the path is up
        self.latencies = []
        pad = bytes(56)
        end = time.monotonic() + seconds
        sent = 0
        while time.monotonic() < end:
            self.pub.put(time.perf_counter_ns().to_bytes(8, "little") + pad)
            sent += 1
            time.sleep(0.001)  # pacing of the probe
        wait_until(lambda: len(self.latencies) >= sent, 5.0, "every latency probe received", POLL)
        self.recording = "none"
        return list(self.latencies)

    def _probe(self) -> bool:
        self.pub.put(time.perf_counter_ns().to_bytes(8, "little") + bytes(56))
        time.sleep(0.05)  # pacing of the probe while the path comes up
        return bool(self.latencies)

    def throughput(self, seconds: float) -> tuple[float, int, int]:
        """(msgs/s, sent, received): 64 B puts as fast as one thread can, BLOCK, until all arrive."""
        self.count = 0
        self.recording = "throughput"
        payload = bytes(64)
        start = time.perf_counter()
        end = start + seconds
        sent = 0
        while time.perf_counter() < end:
            for _ in range(100):
                self.pub.put(payload)
            sent += 100
        with suppress(WaitTimeout):  # reported as received < sent
            wait_until(lambda: self.count >= sent, 20.0, f"every put through the {self.mode} router", 0.01)
        self.recording = "none"
        return self.count / (max(self.last_at, end) - start), sent, self.count

    def close(self) -> None:
        for s in (self.sender, self.receiver):
            if s is not None:
                s.close()
        self.router.stop(timeout=20.0)


def security_cost(rounds: int, lat_s: float, tput_s: float, tmp: Path) -> dict[str, Any]:
    pairs: dict[str, SecuredPair] = {}
    out: dict[str, Any] = {m: {"lat_median_ms": [], "lat_p95_ms": [], "msgs_per_s": [], "sent": 0, "received": 0}
                           for m in ("off", "mtls")}
    try:
        for mode in ("off", "mtls"):
            pairs[mode] = SecuredPair(mode, tmp)
        for i in range(rounds):
            for mode in ("off", "mtls") if i % 2 == 0 else ("mtls", "off"):  # alternate: the machine is noisy
                lat = pairs[mode].latency(lat_s)
                rate, sent, got = pairs[mode].throughput(tput_s)
                o = out[mode]
                o["lat_median_ms"].append(float(np.percentile(lat, 50)))
                o["lat_p95_ms"].append(float(np.percentile(lat, 95)))
                o["msgs_per_s"].append(rate)
                o["sent"] += sent
                o["received"] += got
                say(f"security {mode} round {i + 1}/{rounds}: latency median {o['lat_median_ms'][-1]:.3f} ms, "
                    f"{rate:,.0f} msgs/s ({got}/{sent} received)")
    finally:
        for p in pairs.values():
            p.close()
    return out
