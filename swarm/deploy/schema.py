"""The deployment file: what runs on which host, where it connects, and how it proves who it is.

A pure module: ``parse_deployment(doc, source)`` takes the YAML document (already loaded) and
returns a frozen ``Deployment``, or raises ``DeploymentError`` naming the bad field by its path,
e.g. ``lab.yaml: robots[2].serial: expected a string, got 5``. The fields are declared once, in
swarm.deploy.model (``DeploymentFile`` is the file's top-level map), and validated by the engine
of every config (swarm.core.fields); relative paths, endpoints and ``config`` maps are built
there. ``load_deployment(path)`` is the thin edge that reads the file. The schema is documented
in docs/deployment.md.

Cross-field checks: ids unique per role, every ``host`` and ``router`` named exists, router
``links`` name other routers (and only in mode mtls), endpoints agree with the security mode
(``tcp/`` for off, ``tls/`` for mtls, either for password: ``tls/`` with the routers'
certificates), at most one sim, and a robot or observer on sim hardware needs a sim.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from observer.web.guard import is_loopback
from swarm.core.errors import DeploymentError
from swarm.core.fields import MISSING, FieldError, Problem, convert
from swarm.deploy.model import (
    Deployment,
    DeploymentFile,
    Device,
    Endpoint,
    Host,
    Observer,
    Overrides,
    Robot,
)


class _Reader:
    """Names the deployment file in every error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> DeploymentError:
        return DeploymentError(Problem(path, MISSING, message).message(self.source))


def parse_deployment(doc: Any, source: str, base: Path | None = None) -> Deployment:
    """Validate a loaded deployment document; DeploymentError naming the first bad field."""
    r = _Reader(source)
    base = base or Path(".")
    if isinstance(doc, dict) and isinstance(doc.get("security"), dict) and doc["security"].get("mode") is False:
        # YAML reads a bare `off` as false: accept it as the mode it plainly means
        doc = {**doc, "security": {**doc["security"], "mode": "off"}}

    def build(tp: type, value: Any) -> Any:
        if tp is Path:
            if not isinstance(value, str):
                raise ValueError("expected a path (a string)")
            return (Path(value) if Path(value).is_absolute() else base / value) if value else None
        if tp is Endpoint:
            return Endpoint.parse(value)
        if tp is Overrides:
            return Overrides.parse({} if value is None else value)
        raise NotImplementedError(tp)

    try:
        read: DeploymentFile = convert(doc, DeploymentFile, dec_hook=build)
    except FieldError as exc:
        raise DeploymentError(exc.problem.message(source)) from None
    contents = {f.name: getattr(read, f.name) for f in dataclasses.fields(DeploymentFile)}
    dep = Deployment(**contents, source=source, base=base)
    _check_security(r, dep)
    _check_references(r, dep)
    return dep


def _check_security(r: _Reader, dep: Deployment) -> None:
    if dep.security.mode == "password" and dep.security.passwords is None:
        raise r.fail("security.passwords", "required with mode password (a YAML map principal: password; "
                                           "`swarm deploy passwords FILE` writes one)")
    if dep.security.mode == "mtls" and dep.security.certs is None:
        raise r.fail("security.certs", "required with mode mtls (the folder `swarm certs FILE --out DIR` writes)")
    for i, o in enumerate(dep.observers):
        if dep.security.mode == "password" and dep.security.certs is None and o.http \
                and not is_loopback(o.http.rsplit(":", 1)[0]):
            raise r.fail(f"observers[{i}].http", "a page beyond loopback is served over HTTPS with the "
                                                 "deployment's certificates: give security.certs (swarm certs FILE "
                                                 "--out DIR) or listen on 127.0.0.1")
        if o.camera != "sim" and (o.keys is None or o.homography is None):
            raise r.fail(f"observers[{i}].keys" if o.keys is None else f"observers[{i}].homography",
                         f"required with camera {o.camera!r} (only a sim camera's are generated)")
    for i, router in enumerate(dep.routers):
        if not router.listen:
            raise r.fail(f"routers[{i}].listen", "a router needs at least one endpoint to listen on")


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
    mode = dep.security.mode
    for i, router in enumerate(dep.routers):
        for j, e in enumerate(router.listen):
            if mode == "mtls" and e.proto != "tls":
                raise r.fail(f"routers[{i}].listen[{j}]", f"security mode mtls needs tls/ endpoints, got {e}")
            if mode == "off" and e.proto != "tcp":
                raise r.fail(f"routers[{i}].listen[{j}]", f"security mode off needs tcp/ endpoints, got {e}")
            if mode == "password" and e.proto == "tls" and dep.security.certs is None:
                raise r.fail(f"routers[{i}].listen[{j}]", "a tls/ endpoint in security mode password needs "
                                                          "security.certs (the routers' certificates: swarm certs)")
        if mode == "password" and router.links:
            raise r.fail(f"routers[{i}].links", "linked routers need security mode mtls: usrpwd authenticates "
                                                "only the side that connects, so the router that opens a link "
                                                "would know its peer by a zenoh id anyone can compute")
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
