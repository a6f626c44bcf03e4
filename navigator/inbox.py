"""What the navigator's zenoh callbacks post to its thread: events (task reports, liveliness) and
requests the thread takes and answers (a beacon change, a plan)."""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass

from swarm.core.messages import NavigatorPlan


@dataclass
class Reshape:
    """A change asked by a query (of the projected beacon on ``navigator/{id}/beacon``, or a ``plan``
    on ``navigator/{id}/plan``), taken and answered by the daemon's thread."""

    values: dict[str, float]
    plan: NavigatorPlan | None = None
    error: str = ""
    done: threading.Event = dataclasses.field(default_factory=threading.Event)


@dataclass(frozen=True)
class Event:
    kind: str  # "task" or "alive"
    key: str
    payload: bytes = b""
    present: bool = True  # for "alive": PUT (True) or DELETE (False)
