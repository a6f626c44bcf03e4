"""Where a mobile navigator is, from outside its own odometry: the port, and the simulator's.

``SimTruthFix`` takes the simulator's truth of the navigator's body (``sim/truth/{id}``) at most every
``period`` seconds and adds seeded Gaussian noise of ``sigma_xy`` metres and ``sigma_theta``
radians: what a survey-grade fix (a total station, a motion-capture system) gives. On real
hardware an adapter of the same two methods feeds whatever the lab has.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import zenoh

from swarm.core.errors import SchemaError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.mailbox import Mailbox
from swarm.core.runtime import BadInput
from swarm.core.schema import decode
from swarm.core.sim_messages import Truth


class ExternalFix(Protocol):
    def drain(self) -> list[tuple[int, Pose2]]:
        """The fixes (capture time ns, body in G) received since the last call, oldest first."""
        ...

    def close(self) -> None: ...


class SimTruthFix:
    def __init__(self, *, session: zenoh.Session, keys: Keys, navigator_id: str, bad_input: BadInput,
                 sigma_xy: float, sigma_theta: float, period: float, seed: int) -> None:
        self._key = keys.sim_truth(navigator_id)
        self._rng = np.random.default_rng([seed, 17])
        self._sigma = (sigma_xy, sigma_theta)
        self._period_ns = int(period * 1e9)
        self._last = -self._period_ns
        self._bad = bad_input
        self._fixes: Mailbox[tuple[int, Pose2]] = Mailbox(64)
        self._sub = session.declare_subscriber(self._key, self._on_truth)

    def _on_truth(self, sample: zenoh.Sample) -> None:
        try:
            msg = decode(Truth, sample.payload.to_bytes(), self._key)
        except SchemaError as exc:
            self._bad.record("external fix", exc)
            return
        if msg.t - self._last < self._period_ns:
            return
        self._last = msg.t
        dx, dy = self._rng.normal(0.0, self._sigma[0], 2)
        dth = self._rng.normal(0.0, self._sigma[1])
        self._fixes.put((msg.t, Pose2(msg.x + float(dx), msg.y + float(dy), msg.theta + float(dth))))

    def drain(self) -> list[tuple[int, Pose2]]:
        return self._fixes.drain()

    def close(self) -> None:
        self._sub.undeclare()
