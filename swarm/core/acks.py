"""Waiting for a robot to acknowledge a command: ``robot/{id}/ack`` (``CommandAck``).

    acks = AckWaiter(session, keys)          # subscribes to every robot's acks
    cmd = Command(t=..., kind="stop", id=new_command_id("page"))
    publisher.put(encode(cmd))
    ack = acks.wait(cmd.id, timeout=1.0)     # the CommandAck, or None: not acknowledged in time
    acks.close()

A put that the router drops (no route, access denied, a robot that is not there) is silent in
zenoh; only the robot's own answer says a command arrived. Subscribe before putting: an ack that
comes first is kept (the newest ``keep`` acks, by id), so none is missed.
"""

from __future__ import annotations

import secrets
import threading
from collections import OrderedDict

import zenoh

from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import CommandAck
from swarm.core.schema import decode

ACK_TIMEOUT_S = 1.0  # what `swarm send` and the page wait for a robot's answer


def new_command_id(origin: str) -> str:
    """A fresh id for a command from ``origin`` (``send``, ``page``): unguessable, 64 characters at most."""
    return f"{origin[:40]}-{secrets.token_hex(6)}"


class AckWaiter:
    def __init__(self, session: zenoh.Session, keys: Keys, robot: str = "*", keep: int = 256) -> None:
        self.keys = keys
        self.keep = keep
        self._acks: OrderedDict[str, CommandAck] = OrderedDict()
        self._cond = threading.Condition()
        self.bad = 0  # acks that did not decode
        pattern = keys.pattern("robot_ack") if robot == "*" else keys.robot_ack(robot)
        self._sub = session.declare_subscriber(pattern, self._on_ack)

    def _on_ack(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            self.keys.parse(key)
            ack = decode(CommandAck, sample.payload.to_bytes(), key)
        except (SchemaError, KeyExprError):
            self.bad += 1
            return
        with self._cond:
            self._acks[ack.id] = ack
            while len(self._acks) > self.keep:
                self._acks.popitem(last=False)
            self._cond.notify_all()

    def wait(self, command_id: str, timeout: float = ACK_TIMEOUT_S) -> CommandAck | None:
        """The robot's ack of ``command_id``, waiting up to ``timeout`` s; None if none came."""
        with self._cond:
            self._cond.wait_for(lambda: command_id in self._acks, timeout)
            return self._acks.pop(command_id, None)

    def close(self) -> None:
        self._sub.undeclare()
