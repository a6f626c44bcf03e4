"""Typed message schemas of every key in docs/keys-and-messages.md: the contract and the runtime's additions.

Every value on the wire is a msgpack map with string keys (zenoh encoding
``application/msgpack``) carrying ``t``: the capture time of the data it describes, integer ns
since the Unix epoch. Encode with ``swarm.core.schema.encode(msg)``, decode and validate with
``swarm.core.schema.decode(Cls, payload, key)``. The simulated hardware's messages are in
``swarm.core.sim_messages``, place recognition's in ``swarm.core.site_messages``, the supervisors'
in ``swarm.core.host_messages``; ``swarm.core.message_kinds`` maps every key kind to its schema.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar, Literal

from swarm.core.errors import SchemaError
from swarm.core.schema import ANGLE, COUNT, PIXEL, POS, SPEED, TIME, Float, Schema, Time, length, within

MSGPACK = "application/msgpack"
JSON = "application/json"

def _check_cov(key: str, cov: list[float] | None) -> None:
    if cov is not None and len(cov) != 9:
        raise SchemaError(key, "cov", cov, "must have 9 entries (3x3 row-major)")


@dataclass(frozen=True)
class PoseBeacon(Schema):
    """``robot/{id}/pose/beacon``: the robot's pose R in the beacon frame B at ``t``, a camera frame's
    exposure time: the fix of that frame fused with odometry, or (``fix`` false) the odometry
    prediction through a frame without a fix, never older than the robot's ``max_fix_age``."""

    t: Annotated[Time, TIME]
    beacon: Annotated[str, length(32)]
    x: Annotated[float, POS]
    y: Annotated[float, POS]
    theta: Annotated[float, ANGLE]
    q: Annotated[float, within(0.0, 1.0)]
    seq: Annotated[int, COUNT]
    # additions: covariance of (x, y, theta) row-major 3x3; whether this frame gave a fix; seconds
    # since the last fix; fixes per second over the last seconds
    cov: Annotated[list[Float], length(9)] | None = None
    fix: bool = True
    age: Annotated[float, within(0.0, 1e9)] = 0.0
    rate: Float | None = None
    # addition: the beacon's epoch (``Beacon.epoch``) whose frame B this pose is in
    epoch: Annotated[int, COUNT] = 0

    def check(self, key: str) -> None:
        _check_cov(key, self.cov)


@dataclass(frozen=True)
class PoseGlobal(Schema):
    """``robot/{id}/pose/global``: the robot's pose in the global frame G, by a navigator."""

    t: Annotated[Time, TIME]
    x: Annotated[float, POS]
    y: Annotated[float, POS]
    theta: Annotated[float, ANGLE]
    beacon: Annotated[str, length(32)] = ""
    navigator: Annotated[str, length(32)] = ""
    seq: Annotated[int, COUNT] = 0
    cov: Annotated[list[Float], length(9)] | None = None  # of (X, Y, Theta) in G
    fix: bool = True
    age: Annotated[float, within(0.0, 1e9)] = 0.0  # seconds since the last fix, at t
    epoch: Annotated[int, COUNT] = 0  # the beacon's epoch: converted with that epoch's pose of B in G

    def check(self, key: str) -> None:
        _check_cov(key, self.cov)


@dataclass(frozen=True)
class Odom(Schema):
    """``robot/{id}/odom``: wheel odometry in the robot's odometry frame (its pose at start-up)."""

    t: Annotated[Time, TIME]
    x: Annotated[float, POS]
    y: Annotated[float, POS]
    theta: Annotated[float, ANGLE]
    v: Annotated[float, SPEED]
    w: Annotated[float, SPEED]


@dataclass(frozen=True)
class VizItem:
    wkt: Annotated[str, length(65536)]
    style: Annotated[dict[str, Any], length(32)] | None = None
    label: Annotated[str, length(256)] | None = None


@dataclass(frozen=True)
class Viz(Schema):
    """``robot/{id}/viz/{layer}``: geometry (WKT) in the robot's frame or the world frame."""

    MAX_BYTES: ClassVar[int] = 1024 * 1024
    t: Annotated[Time, TIME]
    frame: Literal["robot", "world"] = "robot"
    items: Annotated[list[VizItem], length(4096)] = field(default_factory=list)


@dataclass(frozen=True)
class Symbol(Schema):
    """``robot/{id}/symbol/{name}`` (addition): state not tied to space, drawn next to the robot.

    ``text``: a state name or short message; ``bars``: a vector (e.g. probabilities) with optional
    ``labels``; ``gauge``: one value between ``lo`` and ``hi``.
    """

    t: Annotated[Time, TIME]
    kind: Literal["text", "bars", "gauge"] = "text"
    text: Annotated[str, length(256)] | None = None
    values: Annotated[list[Float], length(64)] | None = None
    labels: Annotated[list[str], length(64)] | None = None
    lo: Float = 0.0
    hi: Float = 1.0

    def check(self, key: str) -> None:
        if self.kind == "text" and self.text is None:
            raise SchemaError(key, "text", None, "missing (required by kind 'text')")
        if self.kind in ("bars", "gauge") and not self.values:
            raise SchemaError(key, "values", self.values, f"required by kind {self.kind!r}")
        if self.kind == "gauge" and self.values is not None and len(self.values) != 1:
            raise SchemaError(key, "values", self.values, "a gauge has one value")
        if self.labels is not None and self.values is not None and len(self.labels) != len(self.values):
            raise SchemaError(key, "labels", self.labels, "must have one label per value")
        if not self.lo < self.hi:
            raise SchemaError(key, "hi", self.hi, f"must be greater than lo ({self.lo})")


@dataclass(frozen=True)
class Log(Schema):
    """``robot/{id}/log``: one log line."""

    t: Annotated[Time, TIME]
    level: Literal["debug", "info", "warning", "error"] = "info"
    text: Annotated[str, length(8192)] = ""


CommandKind = Literal["velocity", "waypoint", "stop", "resume", "trajectory", "goto-site"]
WaypointFrame = Literal["robot", "beacon", "global", "world"]


@dataclass(frozen=True)
class Command(Schema):
    """``robot/{id}/cmd``: velocity {v, w} (m/s, rad/s), waypoint {x, y, frame}, stop, resume.

    Additions: ``resume`` hands control back to the robot's own behaviour after a stop;
    ``trajectory`` {shape: straight/square/semicircle, size (m), frame beacon/global, direction
    left/right} drives one of the source paper's test trajectories from where the robot stands;
    ``goto-site`` {site} drives over the sites map's edges from the site the robot is at to that
    one and homes there (docs/sites.md).
    A velocity command holds only for the robot's command timeout: a teleoperator repeats it.
    """

    t: Annotated[Time, TIME]
    kind: CommandKind = "stop"
    id: Annotated[str, length(64)] | None = None  # addition: asks for an ack on robot/{id}/ack
    v: Annotated[float, SPEED] | None = None
    w: Annotated[float, SPEED] | None = None
    x: Annotated[float, POS] | None = None
    y: Annotated[float, POS] | None = None
    frame: WaypointFrame | None = None
    shape: Literal["straight", "square", "semicircle"] | None = None
    size: Annotated[float, within(0.01, 20.0)] | None = None
    direction: Literal["left", "right"] | None = None
    site: Annotated[str, length(64)] | None = None

    def check(self, key: str) -> None:
        needs = {"velocity": ("v", "w"), "waypoint": ("x", "y", "frame"), "trajectory": ("shape", "size"),
                 "goto-site": ("site",)}.get(
            self.kind, ())
        for name in needs:
            if getattr(self, name) is None:
                raise SchemaError(key, name, None, f"missing (required by kind {self.kind!r})")


@dataclass(frozen=True)
class CommandAck(Schema):
    """``robot/{id}/ack`` (an addition): the robot's answer to a command that carried an ``id``:
    ``done`` (applied) or ``refused`` with the ``reason`` (not localized, no beacon pose in G...)."""

    t: Annotated[Time, TIME]
    id: Annotated[str, length(64)] = ""
    kind: CommandKind = "stop"
    result: Literal["done", "refused"] = "done"
    reason: Annotated[str, length(256)] = ""


TaskKind = Literal["waypoint", "trajectory", "goto-site", "tour"]


@dataclass(frozen=True)
class TaskReport(Schema):
    """``robot/{id}/task`` (an addition): the robot's task began (``working``), ended as asked
    (``done``: a waypoint reached, a trajectory or a goto-site finished, a tour round completed) or
    ended otherwise (``failed``, with the ``reason``: a stop command, a lost fix, a cut-off link).
    ``t`` is when that happened. A navigator that waits for its robots' tasks moves on once every
    robot it serves reports done (docs/navigator.md)."""

    t: Annotated[Time, TIME]
    task: TaskKind = "waypoint"
    state: Literal["working", "done", "failed"] = "working"
    reason: Annotated[str, length(256)] = ""


@dataclass(frozen=True)
class Beacon(Schema):
    """``beacon/{bid}``: the beacon a navigator projects: geometry, ceiling height, pose of B in G."""

    t: Annotated[Time, TIME]
    ceiling: Annotated[float, within(0.1, 100.0)]
    a: Annotated[float, within(1e-3, 10.0)]
    b: Annotated[float, within(1e-3, 10.0)]
    r: Annotated[float, within(1e-4, 1.0)]
    pose: Annotated[list[Float], length(3)]
    # additions (docs/keys-and-messages.md, "relocation"): the beacon's epoch, one per place it is
    # projected at; it is projected there from ``since`` and, once a relocation is announced, until
    # ``until`` (then dark while the navigator moves); a frame captured outside [since, until)
    # is not of this epoch
    epoch: Annotated[int, COUNT] = 0
    since: Annotated[Time, TIME] | None = None
    until: Annotated[Time, TIME] | None = None
    navigator: Annotated[str, length(32)] = ""

    def check(self, key: str) -> None:
        if len(self.pose) != 3:
            raise SchemaError(key, "pose", self.pose, "must be [X_b, Y_b, Phi_b]")
        if self.since is not None and self.until is not None and self.until < self.since:
            raise SchemaError(key, "until", self.until, f"must not be before since ({self.since})")

    def projected_at(self, t_ns: int) -> bool:
        """Whether a frame captured at ``t_ns`` saw this epoch's beacon (inside [since, until))."""
        return (self.since is None or t_ns >= self.since) and (self.until is None or t_ns < self.until)


@dataclass(frozen=True)
class Projection(Schema):
    """``sim/projector/{navigator}`` (addition): what a navigator's projector shows, for the simulator
    to light the ceiling with: the beacon's disks (``a``, ``b``, ``r`` in metres on the ceiling) at
    ``brightness`` (0..1 of the projector's full output) in ``colour``, or nothing when ``on`` is false."""

    t: Annotated[Time, TIME]
    on: bool = True
    a: Annotated[float, within(1e-3, 10.0)] = 0.45
    b: Annotated[float, within(1e-3, 10.0)] = 0.30
    r: Annotated[float, within(1e-4, 1.0)] = 0.04
    brightness: Annotated[float, within(0.0, 1.0)] = 1.0
    # the disks' colour (red, green, blue, each 0..1): a grey camera sees its luma (an addition)
    colour: Annotated[list[Annotated[float, within(0.0, 1.0)]], length(3)] = field(
        default_factory=lambda: [1.0, 1.0, 1.0])


@dataclass(frozen=True)
class Recall(Schema):
    """``navigator/{id}/recall`` (an addition): the robots this navigator serves whose pose is outside
    its beacon's effective area (epoch ``epoch`` of beacon ``beacon``); a robot named here that runs
    its own behaviour drives back towards B's origin until it is inside again (docs/navigator.md)."""

    t: Annotated[Time, TIME]
    beacon: Annotated[str, length(32)]
    epoch: Annotated[int, COUNT] = 0
    robots: Annotated[list[Annotated[str, length(32)]], length(10000)] = field(default_factory=list)


@dataclass(frozen=True)
class Track(Schema):
    """``observer/{oid}/track/{id}``: an identified robot seen by the observer."""

    t: Annotated[Time, TIME]
    u: Annotated[float, PIXEL]
    v: Annotated[float, PIXEL]
    x: Annotated[float, POS]
    y: Annotated[float, POS]
    theta: Float | None = None


@dataclass(frozen=True)
class NavigatorPlan(Schema):
    """``navigator/{id}/plan`` (addition, put by an operator): a mobile navigator's new stops, B in G
    (X, Y, Phi) and the seconds at each, driven from where it stands (docs/navigator.md)."""

    t: Annotated[Time, TIME]
    stops: Annotated[list[Annotated[list[Float], length(4)]], length(64)] = field(default_factory=list)
    loop: bool = False
    wait_tasks: bool = False  # leave each stop once the robots served there report their tasks done
    leave_empty: Float = 0.0  # leave each stop once the robots served there have all gone for this long, s

    def check(self, key: str) -> None:
        if not self.stops:
            raise SchemaError(key, "stops", self.stops, "a plan needs at least one stop")
        for i, stop in enumerate(self.stops):
            if len(stop) != 4:
                raise SchemaError(key, f"stops[{i}]", stop, "must be [X, Y, PHI, DWELL]")
            if not 0.0 <= stop[3] <= 86400.0:
                raise SchemaError(key, f"stops[{i}]", stop, "its dwell must be within [0, 86400] s")
            if max(abs(stop[0]), abs(stop[1])) > 1e4:
                raise SchemaError(key, f"stops[{i}]", stop, "must be within 10 km of G's origin")
        if not 0.0 <= self.leave_empty <= 3600.0:
            raise SchemaError(key, "leave_empty", self.leave_empty, "must be within [0, 3600] s")


# --- queryable answers -------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotState:
    """One robot's entry in ``swarm/state``."""

    x: Float | None = None
    y: Float | None = None
    theta: Float | None = None
    t: Time | None = None  # capture time of that pose
    age: Float | None = None  # seconds between t and the moment the state was served
    lost: bool = False
    alive: bool = False
    beacon: str | None = None
    seq: int | None = None
    fix_age: Float | None = None  # seconds since the robot's last beacon fix, at the moment served
    navigator: str | None = None  # addition: the navigator whose beacon its pose is in (several navigators)


@dataclass(frozen=True)
class SwarmState(Schema):
    """``swarm/state``: every known robot's latest global pose, with its age."""

    MAX_BYTES: ClassVar[int] = 4 * 1024 * 1024
    t: Annotated[Time, TIME]
    navigator: str = ""
    beacon: str = ""
    robots: Annotated[dict[str, RobotState], length(10000)] = field(default_factory=dict)
    dropped: Annotated[dict[str, int], length(64)] = field(default_factory=dict)
    # additions: an answer holds at most a page of robots (by id; navigator.state_query.PAGE_ROBOTS),
    # so it stays under every receiver's message size; ask ``?page=N`` for the others
    page: Annotated[int, within(1, 10000)] = 1
    pages: Annotated[int, within(1, 10000)] = 1


@dataclass(frozen=True)
class Status(Schema):
    """``robot/{id}/status`` (and ``navigator/{id}/status``): config, last fix, counters."""

    MAX_BYTES: ClassVar[int] = 1024 * 1024
    t: Annotated[Time, TIME]
    id: str = ""
    role: str = ""
    uptime: Float = 0.0
    config: Annotated[dict[str, Any], length(256)] = field(default_factory=dict)
    last_fix: dict[str, Any] | None = None
    counters: Annotated[dict[str, int], length(256)] = field(default_factory=dict)
    mode: str = ""
    host: Annotated[str, length(64)] = ""  # where it runs: the deployment's host name, or hostname
    pid: Annotated[int, COUNT] = 0
    # a navigator's beacon now: epoch, pose [X_b, Y_b, Phi_b] in G, since, until (docs/navigator.md)
    beacon: Annotated[dict[str, Any], length(16)] | None = None
