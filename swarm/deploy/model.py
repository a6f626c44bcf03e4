"""The deployment's model: frozen dataclasses of hosts, routers, devices and security.

Each field is declared once here (type, bounds, default; swarm.core.fields): these classes are the
deployment file's schema, which ``swarm.deploy.schema.parse_deployment`` validates a file against,
then checks across fields. Read by the renderer, the supervisor and the certificate tool; the
file's format is in docs/deployment.md.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from robot.config import Behaviour
from swarm.core.camera import Mount
from swarm.core.errors import DeploymentError
from swarm.core.fields import Meta, positive
from swarm.core.keys import ID_RE, PREFIX_RE

SecurityMode = Literal["off", "password", "mtls"]
SECURITY_MODES: tuple[SecurityMode, ...] = ("off", "password", "mtls")
ENDPOINT_RE = re.compile(r"^(tcp|tls)/(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
OVERRIDE_KEY_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")

Id = Annotated[str, Meta(pattern=ID_RE.pattern, description="an id ([A-Za-z0-9_-]{1,32})")]
Text = Annotated[str, Meta(min_length=1)]
HostAddress = Annotated[str, Meta(pattern=r"^[A-Za-z0-9_.:-]{1,253}$", description="a host name or IP address")]
KeyPrefix = Annotated[str, Meta(pattern=PREFIX_RE.pattern,
                                description="a key prefix (chunks of [A-Za-z0-9_-] separated by '/')")]
HostPort = Annotated[str, Meta(pattern=r"^[A-Za-z0-9_.-]+:\d{1,5}$", description="HOST:PORT")]


class Endpoint(str):
    """A zenoh endpoint ``proto/host:port``: its text, with the parts as attributes."""

    proto: Literal["tcp", "tls"]
    host: str
    port: int

    def __new__(cls, proto: Literal["tcp", "tls"], host: str, port: int) -> Endpoint:
        out = super().__new__(cls, f"{proto}/{host}:{port}")
        out.proto, out.host, out.port = proto, host, port
        return out

    @classmethod
    def parse(cls, text: Any) -> Endpoint:
        """``tcp/HOST:PORT`` or ``tls/HOST:PORT``; ValueError (saying what is expected) if it is neither."""
        m = ENDPOINT_RE.fullmatch(text) if isinstance(text, str) else None
        if not m or not 0 < int(m.group(3)) < 65536:
            raise ValueError("expected a zenoh endpoint tcp/HOST:PORT or tls/HOST:PORT")
        return cls(m.group(1), m.group(2), int(m.group(3)))  # type: ignore[arg-type]

    @property
    def wildcard(self) -> bool:
        return self.host in ("0.0.0.0", "[::]")


class Overrides(tuple[tuple[str, Any], ...]):
    """A device's ``config``: KEY=VALUE overrides of its daemon's config, a map of dotted keys in the file."""

    @classmethod
    def parse(cls, value: Any) -> Overrides:
        """A map of dotted keys (``drive.v_max: 0.1``); ValueError naming the first bad key."""
        if not isinstance(value, dict):
            raise ValueError("expected a map of config keys")
        for key in value:
            if not isinstance(key, str) or not OVERRIDE_KEY_RE.fullmatch(key):
                raise ValueError(f"{key!r} is not a config key (a dotted name such as drive.v_max)")
        return cls(value.items())


@dataclass(frozen=True)
class Host:
    name: Id
    address: HostAddress = "127.0.0.1"  # where the other hosts reach it (clients connect to a router's wildcard)


@dataclass(frozen=True)
class Security:
    mode: SecurityMode = "off"
    passwords: Path | None = None  # password mode: YAML map principal -> password
    certs: Path | None = None  # the folder `swarm certs` writes: mode mtls, or password over tls/


@dataclass(frozen=True)
class Router:
    id: Id
    host: Id
    listen: tuple[Endpoint, ...]
    links: tuple[Id, ...] = ()  # ids of routers this one connects to


@dataclass(frozen=True)
class Device:
    """What every daemon but a router has: an id, the host it runs on, the router it connects to."""

    id: Id
    host: Id
    router: Id


@dataclass(frozen=True)
class Motors:
    """Drive parameters of one robot (robot.config.DriveConfig); None keeps the daemon's default."""

    wheel_base: Annotated[float, positive("m")] | None = None
    v_max: Annotated[float, positive("m/s")] | None = None
    w_max: Annotated[float, positive("rad/s")] | None = None


@dataclass(frozen=True)
class Robot(Device):
    camera: Text = "sim"  # sim (the simulator's frames) or an OpenCV source
    camera_file: Path | None = None  # camera_info YAML
    serial: Text = "sim"  # the motor controller's serial URL, or sim (the simulator's wheels over zenoh)
    mount: Mount | None = None  # overrides the camera file's mount_* values
    motors: Motors = field(default_factory=Motors)
    behaviour: Behaviour = "wander"
    config: Overrides = field(default_factory=Overrides)  # further KEY=VALUE overrides of robot.config.RobotConfig


@dataclass(frozen=True)
class Navigator(Device):
    beacon_id: Id = "b1"
    config: Overrides = field(default_factory=Overrides)  # KEY=VALUE overrides of navigator.config.NavigatorConfig


@dataclass(frozen=True)
class Observer(Device):
    camera: Text = "sim"
    keys: Path | None = None  # the keys file (LED blink codes); none with camera sim: generated with the sim's
    homography: Path | None = None  # H_image_to_world; none with camera sim: the sim's overhead camera
    colours: Path | None = None
    http: HostPort | None = None  # HOST:PORT of its live page
    command: bool = False  # may its page command robots (an operator's right)


@dataclass(frozen=True)
class Sim(Device):
    config: Overrides = field(default_factory=Overrides)  # KEY=VALUE overrides of swarm.sim.config.SimConfig


@dataclass(frozen=True)
class Operator(Device):
    """A person or script allowed to command robots (``swarm send``); not a daemon."""


@dataclass(frozen=True)
class HostSupervisor(Device):
    """A host's ``swarm up``: serves ``host/{host}/status`` for ``swarm ps`` (id = the host's name).

    Not written in the file: every host that runs something has one, a client of a router on the
    host, else of its first device's router."""


@dataclass(frozen=True)
class DeploymentFile:
    """What a deployment file holds: each field is a key of its top-level map."""

    hosts: tuple[Host, ...]
    routers: tuple[Router, ...]
    prefix: KeyPrefix = "swarm"
    security: Security = field(default_factory=Security)
    robots: tuple[Robot, ...] = ()
    navigators: tuple[Navigator, ...] = ()
    observers: tuple[Observer, ...] = ()
    sims: tuple[Sim, ...] = ()
    operators: tuple[Operator, ...] = ()


@dataclass(frozen=True)
class Deployment(DeploymentFile):
    """A deployment file as read: its contents, and where it came from."""

    source: str = ""  # the file's name, for messages
    base: Path = Path(".")  # relative paths in the file are relative to this folder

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
