"""A robot's pose in the beacon frame B, converted to the global frame G (conventions.md):
T_GR = T_GB * T_BR, its covariance turned with B, and the result's wire form."""

from __future__ import annotations

import math

import msgpack

from swarm.core.messages import PoseBeacon, PoseGlobal


def rotate_covariance(cov_in_beacon: list[float], phi: float, c: float | None = None, s: float | None = None
                      ) -> list[float]:
    """A pose covariance (3x3 row-major) of (x, y, theta) in B, expressed in G (B turned by phi in
    G; ``c``, ``s``: its cosine and sine when known): R C R^T with R the rotation by phi about z,
    written out (numpy costs more for a 3x3)."""
    if c is None or s is None:
        c, s = math.cos(phi), math.sin(phi)
    a, b, e, d, f, g, h, i, j = cov_in_beacon
    # M = R C
    m0, m1, m2 = c * a - s * d, c * b - s * f, c * e - s * g
    m3, m4, m5 = s * a + c * d, s * b + c * f, s * e + c * g
    # M R^T (R^T = [[c, s, 0], [-s, c, 0], [0, 0, 1]])
    return [m0 * c - m1 * s, m0 * s + m1 * c, m2,
            m3 * c - m4 * s, m3 * s + m4 * c, m5,
            h * c - i * s, h * s + i * c, j]


def pose_global_wire(msg: PoseBeacon, x: float, y: float, theta: float, navigator: str, cov: list[float] | None
                     ) -> bytes:
    """The wire bytes of the PoseGlobal of ``msg`` at (x, y, theta) in G: what
    ``encode(PoseGlobal(...))`` gives, field for field in its order, packed straight from the values
    (the dataclass and its map cost a navigator several times the pack)."""
    out: bytes = msgpack.packb({"t": msg.t, "x": x, "y": y, "theta": theta, "beacon": msg.beacon,
                                "navigator": navigator, "seq": msg.seq, "cov": cov, "fix": msg.fix, "age": msg.age,
                                "epoch": msg.epoch, "_v": PoseGlobal.VERSION}, use_bin_type=True)
    return out

