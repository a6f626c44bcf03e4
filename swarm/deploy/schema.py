"""The deployment file: what runs on which host, where it connects, and how it proves who it is.

A pure module: ``parse_deployment(doc, source)`` takes the YAML document (already loaded) and
returns a frozen ``Deployment``, or raises ``DeploymentError`` naming the bad field by its path,
e.g. ``lab.yaml: robots[2].serial: expected a string, got 5``. ``load_deployment(path)`` is the
thin edge that reads the file. The schema is documented in docs/deployment.md.

Cross-field checks: ids unique per role, every ``host`` and ``router`` named exists, router
``links`` name other routers, endpoints agree with the security mode (``tcp/`` for off and
password, ``tls/`` for mtls), at most one sim, and a robot or observer on sim hardware needs a sim.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from swarm.core.errors import DeploymentError
from swarm.core.keys import ID_RE, PREFIX_RE
from swarm.deploy.model import (
    SECURITY_MODES,
    Deployment,
    Device,
    Endpoint,
    Host,
    Motors,
    Mount,
    Navigator,
    Observer,
    Operator,
    Robot,
    Router,
    Security,
    Sim,
)

ENDPOINT_RE = re.compile(r"^(tcp|tls)/(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
HOSTNAME_RE = re.compile(r"^[A-Za-z0-9_.:-]{1,253}$")
T = TypeVar("T")


# ---------------------------------------------------------------- field readers


class _Reader:
    """Reads typed fields of a YAML map, naming each by its path on error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> DeploymentError:
        return DeploymentError(f"{self.source}: {path}: {message}")

    def mapping(self, value: Any, path: str, allowed: set[str],
                required: frozenset[str] | set[str] = frozenset()) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path, f"expected a map, got {_show(value)}")
        for key in value:
            if key not in allowed:
                raise self.fail(f"{path}.{key}" if path else str(key),
                                f"unknown field (allowed here: {', '.join(sorted(allowed))})")
        for key in sorted(required):
            if key not in value:
                raise self.fail(f"{path}.{key}" if path else key, "missing (required)")
        return value

    def seq(self, value: Any, path: str) -> list[Any]:
        if value is None:
            return []
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list, got {_show(value)}")
        return value

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(path, f"expected a string, got {_show(value)}")
        return value

    def ident(self, value: Any, path: str) -> str:
        text = self.string(value, path)
        if not ID_RE.fullmatch(text):
            raise self.fail(path, f"{text!r} is not an id: [A-Za-z0-9_-]{{1,32}}")
        return text

    def number(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(path, f"expected a finite number, got {_show(value)}")
        return float(value)

    def positive(self, value: Any, path: str) -> float:
        x = self.number(value, path)
        if x <= 0:
            raise self.fail(path, f"must be positive, got {x}")
        return x

    def boolean(self, value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false, got {_show(value)}")
        return value

    def choice(self, value: Any, path: str, choices: tuple[str, ...]) -> Any:
        if value not in choices:
            raise self.fail(path, f"expected one of {', '.join(choices)}, got {_show(value)}")
        return value

    def endpoint(self, value: Any, path: str) -> Endpoint:
        text = self.string(value, path)
        m = ENDPOINT_RE.fullmatch(text)
        if not m or not 0 < int(m.group(3)) < 65536:
            raise self.fail(path, f"{text!r} is not a zenoh endpoint tcp/HOST:PORT or tls/HOST:PORT")
        return Endpoint(m.group(1), m.group(2), int(m.group(3)))  # type: ignore[arg-type]

    def overrides(self, value: Any, path: str) -> tuple[tuple[str, Any], ...]:
        m = self.mapping(value if value is not None else {}, path, allowed=set(value or {}))
        for key in m:
            if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
                raise self.fail(f"{path}.{key}", "a config key is a dotted name such as drive.v_max")
        return tuple(m.items())

    def path(self, value: Any, path: str, base: Path) -> Path:
        p = Path(self.string(value, path))
        return p if p.is_absolute() else base / p


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _items(r: _Reader, doc: Mapping[str, Any], name: str, read: Callable[[Mapping[str, Any], str], T]) -> tuple[T, ...]:
    return tuple(read(item, f"{name}[{i}]") for i, item in enumerate(r.seq(doc.get(name), name)))


# ---------------------------------------------------------------- the document

TOP = {"prefix", "security", "hosts", "routers", "robots", "navigators", "observers", "sims", "operators"}
DEVICE = {"id", "host", "router"}


def parse_deployment(doc: Any, source: str, base: Path | None = None) -> Deployment:
    """Validate a loaded deployment document; DeploymentError naming the first bad field."""
    r = _Reader(source)
    base = base or Path(".")
    top = r.mapping(doc, "", TOP, required={"hosts", "routers"})
    prefix = r.string(top.get("prefix", "swarm"), "prefix")
    if not PREFIX_RE.fullmatch(prefix):
        raise r.fail("prefix", f"{prefix!r} is not a key prefix (chunks of [A-Za-z0-9_-] separated by '/')")
    security = _security(r, top.get("security", {"mode": "off"}), base)

    def host(m: Mapping[str, Any], p: str) -> Host:
        m = r.mapping(m, p, {"name", "address"}, required={"name"})
        address = r.string(m.get("address", "127.0.0.1"), f"{p}.address")
        if not HOSTNAME_RE.fullmatch(address):
            raise r.fail(f"{p}.address", f"{address!r} is not a host name or IP address")
        return Host(r.ident(m["name"], f"{p}.name"), address)

    def router(m: Mapping[str, Any], p: str) -> Router:
        m = r.mapping(m, p, {"id", "host", "listen", "links"}, required={"id", "host", "listen"})
        listen = tuple(r.endpoint(e, f"{p}.listen[{i}]") for i, e in enumerate(r.seq(m["listen"], f"{p}.listen")))
        if not listen:
            raise r.fail(f"{p}.listen", "a router needs at least one endpoint to listen on")
        links = tuple(r.ident(x, f"{p}.links[{i}]") for i, x in enumerate(r.seq(m.get("links"), f"{p}.links")))
        return Router(r.ident(m["id"], f"{p}.id"), r.ident(m["host"], f"{p}.host"), listen, links)

    def device(m: Mapping[str, Any], p: str, extra: set[str]) -> tuple[Mapping[str, Any], dict[str, str]]:
        m = r.mapping(m, p, DEVICE | extra, required=DEVICE)
        return m, {"id": r.ident(m["id"], f"{p}.id"), "host": r.ident(m["host"], f"{p}.host"),
                   "router": r.ident(m["router"], f"{p}.router")}

    def robot(m: Mapping[str, Any], p: str) -> Robot:
        m, d = device(m, p, {"camera", "camera_file", "serial", "mount", "motors", "behaviour", "config"})
        mount = None
        if m.get("mount") is not None:
            mm = r.mapping(m["mount"], f"{p}.mount", {"yaw", "pitch", "roll", "dx", "dy"})
            mount = Mount(**{k: r.number(v, f"{p}.mount.{k}") for k, v in mm.items()})
        mo = r.mapping(m.get("motors") or {}, f"{p}.motors", {"wheel_base", "v_max", "w_max"})
        motors = Motors(**{k: r.positive(v, f"{p}.motors.{k}") for k, v in mo.items()})
        return Robot(**d, camera=r.string(m.get("camera", "sim"), f"{p}.camera"),
                     camera_file=r.path(m["camera_file"], f"{p}.camera_file", base) if m.get("camera_file") else None,
                     serial=r.string(m.get("serial", "sim"), f"{p}.serial"), mount=mount, motors=motors,
                     behaviour=r.choice(m.get("behaviour", "wander"), f"{p}.behaviour", ("wander", "idle")),
                     config=r.overrides(m.get("config"), f"{p}.config"))

    def navigator(m: Mapping[str, Any], p: str) -> Navigator:
        m, d = device(m, p, {"beacon_id", "config"})
        return Navigator(**d, beacon_id=r.ident(m.get("beacon_id", "b1"), f"{p}.beacon_id"),
                         config=r.overrides(m.get("config"), f"{p}.config"))

    def observer(m: Mapping[str, Any], p: str) -> Observer:
        m, d = device(m, p, {"camera", "keys", "homography", "colours", "http", "command"})
        paths: dict[str, Path | None] = {
            k: r.path(m[k], f"{p}.{k}", base) if m.get(k) else None for k in ("keys", "homography", "colours")}
        camera = r.string(m.get("camera", "sim"), f"{p}.camera")
        if camera != "sim" and (paths["keys"] is None or paths["homography"] is None):
            raise r.fail(f"{p}.keys" if paths["keys"] is None else f"{p}.homography",
                         f"required with camera {camera!r} (only a sim camera's are generated)")
        http = r.string(m["http"], f"{p}.http") if m.get("http") is not None else None
        if http is not None and not re.fullmatch(r"[A-Za-z0-9_.-]+:\d{1,5}", http):
            raise r.fail(f"{p}.http", f"expected HOST:PORT, got {http!r}")
        return Observer(id=d["id"], host=d["host"], router=d["router"], camera=camera, http=http,
                        command=r.boolean(m.get("command", False), f"{p}.command"), keys=paths["keys"],
                        homography=paths["homography"], colours=paths["colours"])

    def sim(m: Mapping[str, Any], p: str) -> Sim:
        m, d = device(m, p, {"config"})
        return Sim(**d, config=r.overrides(m.get("config"), f"{p}.config"))

    def operator(m: Mapping[str, Any], p: str) -> Operator:
        _, d = device(m, p, set())
        return Operator(**d)

    dep = Deployment(
        source=source, base=base, prefix=prefix, security=security,
        hosts=_items(r, top, "hosts", host), routers=_items(r, top, "routers", router),
        robots=_items(r, top, "robots", robot), navigators=_items(r, top, "navigators", navigator),
        observers=_items(r, top, "observers", observer), sims=_items(r, top, "sims", sim),
        operators=_items(r, top, "operators", operator),
    )
    _check_references(r, dep)
    return dep


def _security(r: _Reader, value: Any, base: Path) -> Security:
    m = r.mapping(value, "security", {"mode", "passwords", "certs"}, required={"mode"})
    # YAML reads a bare `off` as false: accept it as the mode it plainly means
    raw = "off" if m["mode"] is False else m["mode"]
    mode = r.choice(raw, "security.mode", SECURITY_MODES)
    passwords = r.path(m["passwords"], "security.passwords", base) if m.get("passwords") else None
    certs = r.path(m["certs"], "security.certs", base) if m.get("certs") else None
    if mode == "password" and passwords is None:
        raise r.fail("security.passwords", "required with mode password (a YAML map principal: password; "
                                           "`swarm deploy passwords FILE` writes one)")
    if mode == "mtls" and certs is None:
        raise r.fail("security.certs", "required with mode mtls (the folder `swarm certs FILE --out DIR` writes)")
    return Security(mode, passwords, certs)


def _check_references(r: _Reader, dep: Deployment) -> None:
    hosts = {h.name for h in dep.hosts}
    routers = {x.id for x in dep.routers}
    if not dep.hosts:
        raise r.fail("hosts", "at least one host is needed")
    if not dep.routers:
        raise r.fail("routers", "at least one router is needed")
    groups: list[tuple[str, tuple[Any, ...]]] = [
        ("hosts", dep.hosts), ("routers", dep.routers), ("robots", dep.robots), ("navigators", dep.navigators),
        ("observers", dep.observers), ("sims", dep.sims), ("operators", dep.operators)]
    for name, items in groups:
        seen: set[str] = set()
        for i, item in enumerate(items):
            key = item.name if isinstance(item, Host) else item.id
            if key in seen:
                raise r.fail(f"{name}[{i}].{'name' if isinstance(item, Host) else 'id'}", f"duplicate {key!r}")
            seen.add(key)
            if not isinstance(item, Host) and item.host not in hosts:
                raise r.fail(f"{name}[{i}].host", f"no host {item.host!r} (hosts: {', '.join(sorted(hosts))})")
            if isinstance(item, Device) and item.router not in routers:
                raise r.fail(f"{name}[{i}].router",
                             f"no router {item.router!r} (routers: {', '.join(sorted(routers))})")
    want = "tls" if dep.security.mode == "mtls" else "tcp"
    for i, router in enumerate(dep.routers):
        for j, e in enumerate(router.listen):
            if e.proto != want:
                raise r.fail(f"routers[{i}].listen[{j}]", f"security mode {dep.security.mode} needs {want}/ "
                                                          f"endpoints, got {e}")
        for j, link in enumerate(router.links):
            if link not in routers or link == router.id:
                raise r.fail(f"routers[{i}].links[{j}]", f"{link!r} is not another router "
                                                         f"(routers: {', '.join(sorted(routers))})")
    if len(dep.sims) > 1:
        raise r.fail("sims[1]", "one simulated world per deployment")
    cameras: list[tuple[str, tuple[Robot | Observer, ...]]] = [("robots", dep.robots), ("observers", dep.observers)]
    for name, with_camera in cameras:
        for i, item in enumerate(with_camera):
            if item.camera == "sim" and not dep.sims:
                raise r.fail(f"{name}[{i}].camera", "camera sim needs a sim in the deployment (sims: [...])")
    for i, robot in enumerate(dep.robots):
        if robot.serial == "sim" and not dep.sims:
            raise r.fail(f"robots[{i}].serial", "serial sim (the simulator's wheels) needs a sim in the deployment")
    sim_observers = [o for o in dep.observers if o.camera == "sim"]
    if len(sim_observers) > 1:
        raise r.fail("observers", "the sim renders one overhead camera: at most one observer with camera sim")
    if sim_observers and sim_observers[0].keys is None and sim_observers[0].host != dep.sims[0].host:
        raise r.fail(f"observers[{dep.observers.index(sim_observers[0])}].host",
                     "an observer of the sim's camera with generated keys runs on the sim's host "
                     f"({dep.sims[0].host}), or give it keys and homography files")


def load_deployment(path: str | Path) -> Deployment:
    """Read and validate a deployment file (relative paths in it are relative to its folder)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise DeploymentError(f"{path}: cannot read the deployment file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise DeploymentError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return parse_deployment(doc, path.name, path.resolve().parent)
