"""The supervisors' messages: ``host/{host}/status``, each ``swarm up`` and the daemons it runs on
its host (``swarm.core.host_status`` serves it, ``swarm ps`` reads it). Same wire rules as
``swarm.core.messages``: msgpack maps with ``t`` in ns since the Unix epoch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, ClassVar

from swarm.core.schema import COUNT, TIME, Float, Schema, Time, length


@dataclass(frozen=True)
class ChildStatus:
    """One daemon as its supervisor sees it (an entry of ``host/{host}/status``)."""

    name: Annotated[str, length(64)]  # e.g. "robot r1"
    role: Annotated[str, length(32)] = ""
    id: Annotated[str, length(32)] = ""
    state: Annotated[str, length(32)] = ""  # running, backoff, failed (crash loop), exited, stopped
    pid: Annotated[int, COUNT] = 0
    uptime: Float = 0.0  # seconds since its latest start (0 when not running)
    restarts: Annotated[int, COUNT] = 0
    last_exit: int | None = None
    alive: bool = False  # its liveliness token is seen by the supervisor
    frozen: bool = False  # its process runs but its token went away (lease expired): stopped or hung
    log: Annotated[str, length(4096)] = ""
    log_dropped: Annotated[int, COUNT] = 0  # its output lines its log could not take (a full disk)


@dataclass(frozen=True)
class HostStatus(Schema):
    """``host/{host}/status``: a supervisor (``swarm up``) and the daemons it runs on its host."""

    MAX_BYTES: ClassVar[int] = 1024 * 1024
    t: Annotated[Time, TIME]
    host: Annotated[str, length(64)]
    pid: Annotated[int, COUNT] = 0
    uptime: Float = 0.0
    children: Annotated[list[ChildStatus], length(1024)] = field(default_factory=list)
