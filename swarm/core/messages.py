"""Typed message schemas of every key in docs/keys-and-messages.md: the contract and the runtime's additions.

Every value on the wire is a msgpack map with string keys (zenoh encoding
``application/msgpack``) carrying ``t``: the capture time of the data it describes, integer ns
since the Unix epoch. Encode with ``swarm.core.schema.encode(msg)``, decode and validate with
``swarm.core.schema.decode(Cls, payload, key)``; ``SCHEMA_BY_KIND`` maps a key kind (swarm.core.keys) to
its schema, which is how generic tools decode whatever they receive.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from swarm.core.errors import SchemaError
from swarm.core.schema import ANGLE, COUNT, PIXEL, POS, SPEED, TIME, Schema, length, within

MSGPACK = "application/msgpack"
JSON = "application/json"

Time = int  # ns since the Unix epoch


def _check_cov(key: str, cov: list[float] | None) -> None:
    if cov is not None and len(cov) != 9:
        raise SchemaError(key, "cov", cov, "must have 9 entries (3x3 row-major)")


@dataclass(frozen=True)
class PoseBeacon(Schema):
    """``robot/{id}/pose/beacon``: the robot's pose R in the beacon frame B at ``t``, a camera frame's
    exposure time: the fix of that frame fused with odometry, or (``fix`` false) the odometry
    prediction through a frame without a fix, never older than the robot's ``max_fix_age``."""

    t: Time = field(metadata=TIME)
    beacon: str = field(metadata=length(32))
    x: float = field(metadata=POS)
    y: float = field(metadata=POS)
    theta: float = field(metadata=ANGLE)
    q: float = field(metadata=within(0.0, 1.0))
    seq: int = field(metadata=COUNT)
    # additions: covariance of (x, y, theta) row-major 3x3; whether this frame gave a fix; seconds
    # since the last fix; fixes per second over the last seconds
    cov: list[float] | None = field(default=None, metadata=length(9))
    fix: bool = True
    age: float = field(default=0.0, metadata=within(0.0, 1e9))
    rate: float | None = None

    def check(self, key: str) -> None:
        _check_cov(key, self.cov)


@dataclass(frozen=True)
class PoseGlobal(Schema):
    """``robot/{id}/pose/global``: the robot's pose in the global frame G, by a navigator."""

    t: Time = field(metadata=TIME)
    x: float = field(metadata=POS)
    y: float = field(metadata=POS)
    theta: float = field(metadata=ANGLE)
    beacon: str = field(default="", metadata=length(32))
    navigator: str = field(default="", metadata=length(32))
    seq: int = field(default=0, metadata=COUNT)
    cov: list[float] | None = field(default=None, metadata=length(9))  # of (X, Y, Theta) in G
    fix: bool = True
    age: float = field(default=0.0, metadata=within(0.0, 1e9))  # seconds since the last fix, at t

    def check(self, key: str) -> None:
        _check_cov(key, self.cov)


@dataclass(frozen=True)
class Odom(Schema):
    """``robot/{id}/odom``: wheel odometry in the robot's odometry frame (its pose at start-up)."""

    t: Time = field(metadata=TIME)
    x: float = field(metadata=POS)
    y: float = field(metadata=POS)
    theta: float = field(metadata=ANGLE)
    v: float = field(metadata=SPEED)
    w: float = field(metadata=SPEED)


@dataclass(frozen=True)
class VizItem:
    wkt: str = field(metadata=length(65536))
    style: dict[str, Any] | None = field(default=None, metadata=length(32))
    label: str | None = field(default=None, metadata=length(256))


@dataclass(frozen=True)
class Viz(Schema):
    """``robot/{id}/viz/{layer}``: geometry (WKT) in the robot's frame or the world frame."""

    MAX_BYTES: ClassVar[int] = 1024 * 1024
    t: Time = field(metadata=TIME)
    frame: Literal["robot", "world"] = "robot"
    items: list[VizItem] = field(default_factory=list, metadata=length(4096))


@dataclass(frozen=True)
class Symbol(Schema):
    """``robot/{id}/symbol/{name}`` (addition): state not tied to space, drawn next to the robot.

    ``text``: a state name or short message; ``bars``: a vector (e.g. probabilities) with optional
    ``labels``; ``gauge``: one value between ``lo`` and ``hi``.
    """

    t: Time = field(metadata=TIME)
    kind: Literal["text", "bars", "gauge"] = "text"
    text: str | None = field(default=None, metadata=length(256))
    values: list[float] | None = field(default=None, metadata=length(64))
    labels: list[str] | None = field(default=None, metadata=length(64))
    lo: float = 0.0
    hi: float = 1.0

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

    t: Time = field(metadata=TIME)
    level: Literal["debug", "info", "warning", "error"] = "info"
    text: str = field(default="", metadata=length(8192))


CommandKind = Literal["velocity", "waypoint", "stop", "resume", "trajectory"]
WaypointFrame = Literal["robot", "beacon", "global", "world"]


@dataclass(frozen=True)
class Command(Schema):
    """``robot/{id}/cmd``: velocity {v, w} (m/s, rad/s), waypoint {x, y, frame}, stop, resume.

    Additions: ``resume`` hands control back to the robot's own behaviour after a stop;
    ``trajectory`` {shape: straight/square/semicircle, size (m), frame beacon/global, direction
    left/right} drives one of the source paper's test trajectories from where the robot stands.
    A velocity command holds only for the robot's command timeout: a teleoperator repeats it.
    """

    t: Time = field(metadata=TIME)
    kind: CommandKind = "stop"
    id: str | None = field(default=None, metadata=length(64))  # addition: asks for an ack on robot/{id}/ack
    v: float | None = field(default=None, metadata=SPEED)
    w: float | None = field(default=None, metadata=SPEED)
    x: float | None = field(default=None, metadata=POS)
    y: float | None = field(default=None, metadata=POS)
    frame: WaypointFrame | None = None
    shape: Literal["straight", "square", "semicircle"] | None = None
    size: float | None = field(default=None, metadata=within(0.01, 20.0))
    direction: Literal["left", "right"] | None = None

    def check(self, key: str) -> None:
        needs = {"velocity": ("v", "w"), "waypoint": ("x", "y", "frame"), "trajectory": ("shape", "size")}.get(
            self.kind, ())
        for name in needs:
            if getattr(self, name) is None:
                raise SchemaError(key, name, None, f"missing (required by kind {self.kind!r})")


@dataclass(frozen=True)
class CommandAck(Schema):
    """``robot/{id}/ack`` (an addition): the robot's answer to a command that carried an ``id``:
    ``done`` (applied) or ``refused`` with the ``reason`` (not localized, no beacon pose in G...)."""

    t: Time = field(metadata=TIME)
    id: str = field(default="", metadata=length(64))
    kind: CommandKind = "stop"
    result: Literal["done", "refused"] = "done"
    reason: str = field(default="", metadata=length(256))


@dataclass(frozen=True)
class Beacon(Schema):
    """``beacon/{bid}``: the beacon a navigator projects: geometry, ceiling height, pose of B in G."""

    t: Time = field(metadata=TIME)
    ceiling: float = field(metadata=within(0.1, 100.0))
    a: float = field(metadata=within(1e-3, 10.0))
    b: float = field(metadata=within(1e-3, 10.0))
    r: float = field(metadata=within(1e-4, 1.0))
    pose: list[float] = field(metadata=length(3))

    def check(self, key: str) -> None:
        if len(self.pose) != 3:
            raise SchemaError(key, "pose", self.pose, "must be [X_b, Y_b, Phi_b]")


@dataclass(frozen=True)
class Track(Schema):
    """``observer/{oid}/track/{id}``: an identified robot seen by the observer."""

    t: Time = field(metadata=TIME)
    u: float = field(metadata=PIXEL)
    v: float = field(metadata=PIXEL)
    x: float = field(metadata=POS)
    y: float = field(metadata=POS)
    theta: float | None = None


@dataclass(frozen=True)
class Truth(Schema):
    """``sim/truth/{id}``: ground truth pose of a simulated robot in G."""

    t: Time = field(metadata=TIME)
    x: float = field(metadata=POS)
    y: float = field(metadata=POS)
    theta: float = field(metadata=ANGLE)


# --- the simulated hardware (additions) -------------------------------------------------------


@dataclass(frozen=True)
class CameraFrame(Schema):
    """``sim/camera/{id}``: one raw camera frame; ``t`` is the exposure instant."""

    MAX_BYTES: ClassVar[int] = 64 * 1024 * 1024
    t: Time = field(metadata=TIME)
    seq: int = field(metadata=COUNT)
    width: int = field(metadata=within(1, 16384))
    height: int = field(metadata=within(1, 16384))
    encoding: Literal["mono8", "bgr8"]
    data: bytes

    def check(self, key: str) -> None:
        channels = 1 if self.encoding == "mono8" else 3
        if len(self.data) != self.width * self.height * channels:
            raise SchemaError(
                key, "data", f"<{len(self.data)} bytes>",
                f"must hold {self.width}x{self.height}x{channels} bytes for {self.encoding}",
            )


@dataclass(frozen=True)
class WheelCommand(Schema):
    """``sim/wheels/{id}``: wheel surface speeds (m/s) the motor controller should hold."""

    t: Time = field(metadata=TIME)
    left: float = field(metadata=within(-10.0, 10.0))
    right: float = field(metadata=within(-10.0, 10.0))


@dataclass(frozen=True)
class Encoders(Schema):
    """``sim/encoders/{id}``: cumulative distance rolled by each wheel (m) since power-up."""

    t: Time = field(metadata=TIME)
    left: float
    right: float


# --- place recognition (additions, docs/sites.md) ---------------------------------------------


@dataclass(frozen=True)
class SiteRecognition(Schema):
    """``robot/{id}/site``: which learned site the robot's upward camera shows; ``t`` is the frame's
    exposure time. ``site`` None: no site (every score NIL, or ambiguous: ``reason``); ``scores``
    by site, None for NIL; ``lost``: the beacon was lost then (published every ``sites.period``
    while it is; a query answers at any time)."""

    MAX_BYTES: ClassVar[int] = 256 * 1024
    t: Time = field(metadata=TIME)
    site: str | None = field(default=None, metadata=length(64))
    scores: dict[str, float | None] = field(default_factory=dict, metadata=length(4096))
    method: Literal["F", "S", "S2"] = "S2"
    ms: float = field(default=0.0, metadata=within(0.0, 1e7))
    reason: str = field(default="", metadata=length(512))
    lost: bool = False


@dataclass(frozen=True)
class SiteLearned(Schema):
    """The answer of ``robot/{id}/site/learn?name=NAME``: the newest frame stored as site NAME's
    reference, its templates [[x, y, K], ...] (pixels of the map's images), how many references the
    site has now, and the other sites whose automatic templates were chosen again."""

    t: Time = field(metadata=TIME)
    site: str = field(metadata=length(64))
    templates: list[list[int]] = field(default_factory=list, metadata=length(64))
    references: int = field(default=1, metadata=COUNT)
    rechosen: list[str] = field(default_factory=list, metadata=length(4096))


@dataclass(frozen=True)
class SimLighting(Schema):
    """``sim/lighting``: the simulated ceiling's lighting configuration (C1..C8, swarm.sim.ceilings)."""

    t: Time = field(metadata=TIME)
    lighting: str = field(metadata=length(8))
    description: str = field(default="", metadata=length(256))


# --- queryable answers -------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotState:
    """One robot's entry in ``swarm/state``."""

    x: float | None = None
    y: float | None = None
    theta: float | None = None
    t: Time | None = None  # capture time of that pose
    age: float | None = None  # seconds between t and the moment the state was served
    lost: bool = False
    alive: bool = False
    beacon: str | None = None
    seq: int | None = None
    fix_age: float | None = None  # seconds since the robot's last beacon fix, at the moment served


@dataclass(frozen=True)
class SwarmState(Schema):
    """``swarm/state``: every known robot's latest global pose, with its age."""

    MAX_BYTES: ClassVar[int] = 4 * 1024 * 1024
    t: Time = field(metadata=TIME)
    navigator: str = ""
    beacon: str = ""
    robots: dict[str, RobotState] = field(default_factory=dict, metadata=length(10000))
    dropped: dict[str, int] = field(default_factory=dict, metadata=length(64))


@dataclass(frozen=True)
class Status(Schema):
    """``robot/{id}/status`` (and ``navigator/{id}/status``): config, last fix, counters."""

    MAX_BYTES: ClassVar[int] = 1024 * 1024
    t: Time = field(metadata=TIME)
    id: str = ""
    role: str = ""
    uptime: float = 0.0
    config: dict[str, Any] = field(default_factory=dict, metadata=length(256))
    last_fix: dict[str, Any] | None = None
    counters: dict[str, int] = field(default_factory=dict, metadata=length(256))
    mode: str = ""
    host: str = field(default="", metadata=length(64))  # where it runs: the deployment's host name, or hostname
    pid: int = field(default=0, metadata=COUNT)


@dataclass(frozen=True)
class ChildStatus:
    """One daemon as its supervisor sees it (an entry of ``host/{host}/status``)."""

    name: str = field(metadata=length(64))  # e.g. "robot r1"
    role: str = field(default="", metadata=length(32))
    id: str = field(default="", metadata=length(32))
    state: str = field(default="", metadata=length(32))  # running, backoff, failed (crash loop), exited, stopped
    pid: int = field(default=0, metadata=COUNT)
    uptime: float = 0.0  # seconds since its latest start (0 when not running)
    restarts: int = field(default=0, metadata=COUNT)
    last_exit: int | None = None
    alive: bool = False  # its liveliness token is seen by the supervisor
    frozen: bool = False  # its process runs but its token went away (lease expired): stopped or hung
    log: str = field(default="", metadata=length(4096))
    log_dropped: int = field(default=0, metadata=COUNT)  # its output lines its log could not take (a full disk)


@dataclass(frozen=True)
class HostStatus(Schema):
    """``host/{host}/status``: a supervisor (``swarm up``) and the daemons it runs on its host."""

    MAX_BYTES: ClassVar[int] = 1024 * 1024
    t: Time = field(metadata=TIME)
    host: str = field(metadata=length(64))
    pid: int = field(default=0, metadata=COUNT)
    uptime: float = 0.0
    children: list[ChildStatus] = field(default_factory=list, metadata=length(1024))


SCHEMA_BY_KIND: dict[str, type[Schema]] = {
    "robot_pose_beacon": PoseBeacon,
    "robot_pose_global": PoseGlobal,
    "robot_odom": Odom,
    "robot_viz": Viz,
    "robot_log": Log,
    "robot_symbol": Symbol,
    "robot_cmd": Command,
    "robot_ack": CommandAck,
    "robot_status": Status,
    "navigator_status": Status,
    "observer_status": Status,
    "beacon": Beacon,
    "observer_track": Track,
    "sim_truth": Truth,
    "sim_camera": CameraFrame,
    "sim_overhead": CameraFrame,
    "sim_wheels": WheelCommand,
    "sim_encoders": Encoders,
    "state": SwarmState,
    "robot_site": SiteRecognition,
    "robot_site_learn": SiteLearned,
    "sim_lighting": SimLighting,
}
