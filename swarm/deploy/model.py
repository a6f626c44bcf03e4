"""The deployment's model: frozen dataclasses of hosts, routers, devices and security.

Built only by ``swarm.deploy.schema.parse_deployment`` (which validates every field); read by the
renderer, the supervisor and the certificate tool. The file's schema is in docs/deployment.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from swarm.core.errors import DeploymentError

SecurityMode = Literal["off", "password", "mtls"]
SECURITY_MODES: tuple[SecurityMode, ...] = ("off", "password", "mtls")


@dataclass(frozen=True)
class Endpoint:
    """A zenoh endpoint ``proto/host:port``."""

    proto: Literal["tcp", "tls"]
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.proto}/{self.host}:{self.port}"

    @property
    def wildcard(self) -> bool:
        return self.host in ("0.0.0.0", "[::]")


@dataclass(frozen=True)
class Host:
    name: str
    address: str  # where the other hosts reach it (clients connect to a router's wildcard listen here)


@dataclass(frozen=True)
class Security:
    mode: SecurityMode = "off"
    passwords: Path | None = None  # password mode: YAML map principal -> password
    certs: Path | None = None  # mtls mode: the folder `swarm certs` writes


@dataclass(frozen=True)
class Router:
    id: str
    host: str
    listen: tuple[Endpoint, ...]
    links: tuple[str, ...] = ()  # ids of routers this one connects to


@dataclass(frozen=True)
class Device:
    """What every daemon but a router has: an id, the host it runs on, the router it connects to."""

    id: str
    host: str
    router: str


@dataclass(frozen=True)
class Mount:
    """The camera's mounting in the robot frame R (conventions.md): radians and metres."""

    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    dx: float = 0.0
    dy: float = 0.0


@dataclass(frozen=True)
class Motors:
    """Drive parameters of one robot (robot.config.DriveConfig); None keeps the daemon's default."""

    wheel_base: float | None = None
    v_max: float | None = None
    w_max: float | None = None


@dataclass(frozen=True)
class Robot(Device):
    camera: str = "sim"  # sim (the simulator's frames) or an OpenCV source
    camera_file: Path | None = None  # camera_info YAML
    serial: str = "sim"  # the motor controller's serial URL, or sim (the simulator's wheels over zenoh)
    mount: Mount | None = None  # overrides the camera file's mount_* values
    motors: Motors = field(default_factory=Motors)
    behaviour: Literal["wander", "idle"] = "wander"
    config: tuple[tuple[str, Any], ...] = ()  # further KEY=VALUE overrides of robot.config.RobotConfig


@dataclass(frozen=True)
class Navigator(Device):
    beacon_id: str = "b1"
    config: tuple[tuple[str, Any], ...] = ()  # KEY=VALUE overrides of navigator.config.NavigatorConfig


@dataclass(frozen=True)
class Observer(Device):
    camera: str = "sim"
    keys: Path | None = None  # the keys file (LED blink codes); none with camera sim: generated with the sim's
    homography: Path | None = None  # H_image_to_world; none with camera sim: the sim's overhead camera
    colours: Path | None = None
    http: str | None = None  # HOST:PORT of its live page
    command: bool = False  # may its page command robots (an operator's right)


@dataclass(frozen=True)
class Sim(Device):
    config: tuple[tuple[str, Any], ...] = ()  # KEY=VALUE overrides of swarm.sim.config.SimConfig


@dataclass(frozen=True)
class Operator(Device):
    """A person or script allowed to command robots (``swarm send``); not a daemon."""


@dataclass(frozen=True)
class HostSupervisor(Device):
    """A host's ``swarm up``: serves ``host/{host}/status`` for ``swarm ps`` (id = the host's name).

    Not written in the file: every host that runs something has one, a client of a router on the
    host, else of its first device's router."""


@dataclass(frozen=True)
class Deployment:
    source: str  # the file's name, for messages
    base: Path  # relative paths in the file are relative to this folder
    prefix: str
    security: Security
    hosts: tuple[Host, ...]
    routers: tuple[Router, ...]
    robots: tuple[Robot, ...] = ()
    navigators: tuple[Navigator, ...] = ()
    observers: tuple[Observer, ...] = ()
    sims: tuple[Sim, ...] = ()
    operators: tuple[Operator, ...] = ()

    def host(self, name: str) -> Host:
        for h in self.hosts:
            if h.name == name:
                return h
        raise DeploymentError(f"{self.source}: no host {name!r} (hosts: {', '.join(h.name for h in self.hosts)})")

    def router(self, rid: str) -> Router:
        return next(r for r in self.routers if r.id == rid)

    def devices(self) -> list[tuple[str, Device]]:
        """(role, device) of every principal but the routers, in file order by role."""
        out: list[tuple[str, Device]] = []
        out += [("sim", d) for d in self.sims]
        out += [("navigator", d) for d in self.navigators]
        out += [("observer", d) for d in self.observers]
        out += [("robot", d) for d in self.robots]
        out += [("operator", d) for d in self.operators]
        out += [("host", d) for d in self.supervisors()]
        return out

    def supervisors(self) -> list[HostSupervisor]:
        """The ``swarm up`` of every host that runs a router or a daemon (operators are not daemons)."""
        out = []
        daemons = [*self.sims, *self.navigators, *self.observers, *self.robots]
        for h in self.hosts:
            router = next((r.id for r in self.routers if r.host == h.name), None)
            router = router or next((d.router for d in daemons if d.host == h.name), None)
            if router is not None:
                out.append(HostSupervisor(id=h.name, host=h.name, router=router))
        return out

    def principals(self) -> list[str]:
        """Every principal name (username, certificate common name): ``role-id``."""
        return [principal("router", r.id) for r in self.routers] + [principal(role, d.id) for role, d in self.devices()]


def principal(role: str, id_: str) -> str:
    """The name a daemon authenticates as: its role and id, e.g. ``robot-r1``."""
    return f"{role}-{id_}"
