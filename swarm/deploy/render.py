"""From a deployment and a host name to what runs there: each process's command line and the
files it reads (its zenoh JSON5 config, a router's password dictionary, generated LED blink codes,
a robot's camera file with its mount).

Pure: ``render_host`` returns a ``HostPlan``; nothing is written or started here (``swarm deploy
render`` writes the files, ``swarm up FILE`` writes them and starts the processes). File
contents that depend on other files (a robot's base camera file, for its mount) come through an
injected ``read_text``.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from navigator.config import NavigatorConfig
from observer.blink_codes import dump_blink_codes, generate_blink_codes
from observer.homography import dump_homography
from observer.web.guard import is_loopback
from robot.config import RobotConfig
from swarm.core.camera import default_camera_file, dump_camera_info
from swarm.core.config import apply_mapping
from swarm.core.errors import ConfigError, DeploymentError
from swarm.core.session import DEFAULT_LEASE_MS, RECONNECT, max_message_bytes
from swarm.deploy.acl import access_control, router_zid
from swarm.deploy.model import Deployment, Device, Endpoint, Navigator, Robot, Sim, principal
from swarm.deploy.secrets import router_users
from swarm.sim.config import SimConfig
from swarm.sim.overhead_camera import sim_overhead_camera
from swarm.sim.profiles import apply_profile

SCOUTING_OFF = {"multicast": {"enabled": False}, "gossip": {"enabled": False}}


@dataclass(frozen=True)
class File:
    name: str  # relative to the output folder
    text: str
    secret: bool = False  # written readable by its owner only


@dataclass(frozen=True)
class Process:
    name: str  # "router room1", "robot r1"
    role: str
    id: str
    args: tuple[str, ...]  # after `swarm`
    is_router: bool = False
    stop_wave: int = 0


@dataclass(frozen=True)
class HostPlan:
    host: str
    processes: tuple[Process, ...]
    files: tuple[File, ...]

    def router_endpoints(self, dep: Deployment) -> list[Endpoint]:
        return [e for p in self.processes if p.is_router for e in dep.router(p.id).listen]


def dial(dep: Deployment, router_id: str) -> list[str]:
    """The endpoints others connect to for ``router_id`` (a wildcard listen becomes its host's address)."""
    r = dep.router(router_id)
    return [str(Endpoint(e.proto, dep.host(r.host).address, e.port)) if e.wildcard else str(e) for e in r.listen]


def _tls(dep: Deployment, name: str, *, listen: bool) -> dict[str, Any]:
    """The TLS link settings of principal ``name``: mutual in mode mtls; in mode password the server
    side only (a router shows its certificate, a client checks it against the CA; passwords say who
    the client is)."""
    assert dep.security.certs is not None  # checked by the schema for mode mtls and for tls/ in password
    certs = dep.security.certs.resolve()
    tls: dict[str, Any] = {"root_ca_certificate": str(certs / "ca.pem")}
    if dep.security.mode == "mtls":
        tls.update({"enable_mtls": True, "connect_certificate": str(certs / f"{name}.pem"),
                    "connect_private_key": str(certs / f"{name}.key")})
    if listen:
        tls["listen_certificate"] = str(certs / f"{name}.pem")
        tls["listen_private_key"] = str(certs / f"{name}.key")
    return {"link": {"tls": tls}}


def router_config(dep: Deployment, router_id: str, *, passwords: Mapping[str, str] | None,
                  dictionary: Path | None) -> dict[str, Any]:
    """The zenoh config of router ``router_id``: listen, links, authentication, access control."""
    r = dep.router(router_id)
    name = principal("router", router_id)
    conf: dict[str, Any] = {
        "id": router_zid(router_id), "mode": "router",
        "listen": {"endpoints": [str(e) for e in r.listen]},
        "connect": {"endpoints": [e for link in r.links for e in dial(dep, link)]},
        "scouting": SCOUTING_OFF,
    }
    if dep.security.mode == "password":
        assert passwords is not None and dictionary is not None
        conf["transport"] = {"auth": {"usrpwd": {"user": name, "password": passwords[name],
                                                 "dictionary_file": str(dictionary)}}}
        if any(e.proto == "tls" for e in r.listen):  # passwords over server-authenticated TLS
            conf["transport"].update(_tls(dep, name, listen=True))
    elif dep.security.mode == "mtls":
        conf["transport"] = _tls(dep, name, listen=True)
    if dep.security.mode != "off":
        conf["access_control"] = access_control(dep, router_id)
    return _liveness(conf, "router")


def client_config(dep: Deployment, role: str, device: Device, *, passwords: Mapping[str, str] | None
                  ) -> dict[str, Any]:
    """The zenoh config of a daemon or tool: a client of its router, with its credentials."""
    name = principal(role, device.id)
    conf: dict[str, Any] = {"mode": "client", "connect": {"endpoints": dial(dep, device.router)},
                            "listen": {"endpoints": []}, "scouting": SCOUTING_OFF}
    if dep.security.mode == "password":
        assert passwords is not None
        conf["transport"] = {"auth": {"usrpwd": {"user": name, "password": passwords[name]}}}
        if any(e.proto == "tls" for e in dep.router(device.router).listen):  # it checks its router's certificate
            conf["transport"].update(_tls(dep, name, listen=False))
    elif dep.security.mode == "mtls":
        conf["transport"] = _tls(dep, name, listen=False)
    return _liveness(conf, role)


def _liveness(conf: dict[str, Any], role: str) -> dict[str, Any]:
    """The lease, reconnect and message-size settings of swarm.core.session's defaults: a frozen process
    or a cut link is noticed within 3 s (zenoh's default: 10 s), a session is back ~0.1 s after its
    router is, and a message larger than the role ever receives is dropped (zenoh's default: 1 GiB)."""
    link = conf.setdefault("transport", {}).setdefault("link", {})
    link["tx"] = {"lease": DEFAULT_LEASE_MS, "keep_alive": 4}
    link["rx"] = {"max_message_size": max_message_bytes(role)}
    conf["connect"]["retry"] = dict(RECONNECT)
    return conf


def json5(conf: Mapping[str, Any], comment: str) -> str:
    """A zenoh config as a JSON5 file (JSON is JSON5) with a comment line on top."""
    return f"// {comment}\n" + json.dumps(conf, indent=2) + "\n"


def _override_args(overrides: tuple[tuple[str, Any], ...]) -> list[str]:
    return [f"{k}={_compact(v)}" for k, v in overrides]


def _compact(value: Any) -> str:
    """A value as the daemons' KEY=VALUE parser reads it (JSON is YAML)."""
    return json.dumps(value, separators=(",", ":"))


def _nested(overrides: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for dotted, value in overrides:
        node = out
        *head, last = dotted.split(".")
        for part in head:
            node = node.setdefault(part, {})
        node[last] = value
    return out


def check_overrides(dep: Deployment) -> None:
    """Apply each device's ``config`` to its daemon's defaults: a bad key fails here, naming its field."""

    groups: list[tuple[str, tuple[Robot | Navigator | Sim, ...], Any]] = [
        ("robots", dep.robots, RobotConfig()), ("navigators", dep.navigators, NavigatorConfig()),
        ("sims", dep.sims, SimConfig())]
    for name, items, default in groups:
        for i, item in enumerate(items):
            try:
                apply_mapping(default, _nested(item.config), f"{dep.source}: {name}[{i}].config")
            except ConfigError as exc:
                raise DeploymentError(str(exc)) from None


def sim_robot_ids(dep: Deployment) -> list[str]:
    """The robots the sim simulates: those with a sim camera or sim wheels."""
    return [r.id for r in dep.robots if r.camera == "sim" or r.serial == "sim"]


def _sim_observer_files(dep: Deployment) -> tuple[str, str, str]:
    """The keys file (LED blink codes) for the sim's robots, the sim overhead camera's H_IW (on
    undistorted pixels) and its camera file (K and the lens' distortion), as file texts."""


    ids = sim_robot_ids(dep)
    codes = [dataclasses.replace(k, id=rid) for k, rid in zip(generate_blink_codes(len(ids)), ids)]
    nested = _nested(dep.sims[0].config)
    first = apply_mapping(SimConfig(), nested, "sim")
    cfg = apply_mapping(apply_profile(SimConfig(), first.profile), nested, "sim")
    camera = sim_overhead_camera(cfg)
    return (dump_blink_codes(codes), dump_homography(camera.H_image_to_world),
            dump_camera_info(camera.camera_info("sim overhead")))


def render_host(dep: Deployment, host: str, *, out: Path, passwords: Mapping[str, str] | None = None,
                read_text: Callable[[Path], str] = lambda p: p.read_text()) -> HostPlan:
    """Every process of ``host`` with its files, to be written in ``out`` (paths in configs point there)."""
    dep.host(host)  # a name not in the file fails here
    check_overrides(dep)
    if dep.security.mode == "password" and passwords is None:
        raise DeploymentError(f"{dep.source}: security mode password needs the passwords file")
    out = out.resolve()
    files: list[File] = []
    procs: list[Process] = []
    p = dep.prefix
    common = ["--prefix", p]

    def zconf(role: str, id_: str, conf: Mapping[str, Any]) -> str:
        fname = f"{role}-{id_}.json5"
        files.append(File(fname, json5(conf, f"{role} {id_} on {host}: rendered by swarm deploy render from "
                                             f"{dep.source}"), secret=dep.security.mode == "password"))
        return str(out / fname)

    routers_here = [r for r in dep.routers if r.host == host]
    for r in routers_here:
        dictionary = out / f"users-{r.id}.txt"  # the passwords of who connects to this router, no one else's
        if dep.security.mode == "password":
            assert passwords is not None
            files.append(File(dictionary.name, "".join(f"{n}:{passwords[n]}\n" for n in router_users(dep, r.id)),
                              secret=True))
        path = zconf("router", r.id, router_config(dep, r.id, passwords=passwords, dictionary=dictionary))
        procs.append(Process(f"router {r.id}", "router", r.id, ("router", "--id", r.id, "--zenoh-config", path,
                                                                  *common), is_router=True))
    sim_observer = next((o for o in dep.observers if o.camera == "sim"), None)
    generated: dict[str, str] = {}
    for s in (x for x in dep.sims if x.host == host):
        extra = [f"robots={_compact(sim_robot_ids(dep))}"]
        if sim_observer is None:
            extra.append("overhead.enabled=false")
        else:
            extra.append(f"overhead.id={sim_observer.id}")
            if sim_observer.keys is None:
                keys_text, h_text, camera_text = _sim_observer_files(dep)
                files += [File("observer-keys.yaml", keys_text), File("observer-homography.yaml", h_text),
                          File("observer-camera.yaml", camera_text)]
                generated = {"keys": str(out / "observer-keys.yaml"),
                             "homography": str(out / "observer-homography.yaml"),
                             "camera": str(out / "observer-camera.yaml")}
            extra.append(f"overhead.keys_file={generated.get('keys') or sim_observer.keys}")
        path = zconf("sim", s.id, client_config(dep, "sim", s, passwords=passwords))
        procs.append(Process(f"sim {s.id}", "sim", s.id, ("sim", "--id", s.id, "--zenoh-config", path, *common,
                                                            *extra, *_override_args(s.config)), stop_wave=1))
    for n in (x for x in dep.navigators if x.host == host):
        path = zconf("navigator", n.id, client_config(dep, "navigator", n, passwords=passwords))
        procs.append(Process(f"navigator {n.id}", "navigator", n.id, (
            "navigator", "--id", n.id, "--beacon-id", n.beacon_id, "--zenoh-config", path, *common,
            *_override_args(n.config))))
    for o in (x for x in dep.observers if x.host == host):
        path = zconf("observer", o.id, client_config(dep, "observer", o, passwords=passwords))
        keys = str(o.keys) if o.keys else generated.get("keys")
        hom = str(o.homography) if o.homography else generated.get("homography")
        if keys is None or hom is None:
            raise DeploymentError(f"{dep.source}: observer {o.id}: its generated keys come with the sim's host")
        args = ["observer", "run", "--id", o.id, "--camera", o.camera, "--keys", keys, "--homography", hom]
        args += ["--colours", str(o.colours)] if o.colours else []
        # the sim's lens comes with its generated files (H is on undistorted pixels)
        args += ["--camera-file", generated["camera"]] if not o.homography and "camera" in generated else []
        args += ["--http", o.http] if o.http else []
        args += ["--http-commands"] if o.http and o.command else []  # its page commands robots only when allowed
        if o.http and (o.command or not is_loopback(o.http.rsplit(":", 1)[0])):
            # a page that commands robots, or is reached beyond loopback, has a login: the observer
            # makes its token here on first start (0600), for the operator to read on this host
            args += ["--http-token-file", str(out / f"observer-{o.id}-page.token")]
        if o.http and dep.security.mode != "off" and dep.security.certs is not None \
                and not is_loopback(o.http.rsplit(":", 1)[0]):
            # beyond loopback the page is HTTPS, with the observer's own certificate of the lab's CA
            certs = dep.security.certs.resolve()
            name = principal("observer", o.id)
            args += ["--http-cert", str(certs / f"{name}.pem"), "--http-key", str(certs / f"{name}.key")]
        procs.append(Process(f"observer {o.id}", "observer", o.id, (*args, "--zenoh-config", path, *common)))
    for rb in (x for x in dep.robots if x.host == host):
        path = zconf("robot", rb.id, client_config(dep, "robot", rb, passwords=passwords))
        args = ["robot", "--id", rb.id, "--camera", rb.camera, "--motors", rb.serial, "--behaviour", rb.behaviour]
        if rb.mount is not None:
            base = rb.camera_file or default_camera_file()
            doc = yaml.safe_load(read_text(base))
            if not isinstance(doc, dict):
                raise DeploymentError(f"{dep.source}: robot {rb.id}: camera file {base} is not a YAML map")
            doc.update({f"mount_{k}": getattr(rb.mount, k) for k in ("yaw", "pitch", "roll", "dx", "dy")})
            fname = f"robot-{rb.id}-camera.yaml"
            files.append(File(fname, f"# {base} with the mount of robot {rb.id} from {dep.source}\n"
                                     + yaml.safe_dump(doc, sort_keys=False)))
            args += ["--camera-file", str(out / fname)]
        elif rb.camera_file is not None:
            args += ["--camera-file", str(rb.camera_file)]
        drive = [f"drive.{k}={v}" for k, v in vars(rb.motors).items() if v is not None]
        procs.append(Process(f"robot {rb.id}", "robot", rb.id, (*args, "--zenoh-config", path, *common, *drive,
                                                                 *_override_args(rb.config))))
    for op in (x for x in dep.operators if x.host == host):
        zconf("operator", op.id, client_config(dep, "operator", op, passwords=passwords))
    for sup in (x for x in dep.supervisors() if x.host == host):  # swarm up's own session, for swarm ps
        zconf("host", sup.id, client_config(dep, "host", sup, passwords=passwords))
    files += _unit_environments(procs, dep.source)
    return HostPlan(host, tuple(procs), tuple(files))


def _unit_environments(procs: list[Process], source: str) -> list[File]:
    """``ROLE-ID.env`` per process for the systemd units (``ExecStart=swarm $SWARM_ARGS``, which
    splits the value at whitespace); a host with one router also gets ``router.env`` for the
    non-template ``swarm-router.service``. An argument with whitespace, a quote or a backslash
    cannot be carried so: its file says why instead (``swarm up`` is not affected)."""
    out = []
    for p in procs:
        bad = [a for a in p.args if any(c.isspace() or c in "'\\" for c in a)]
        head = f"# {p.name}: rendered from {source}\n"
        if bad:
            text = head + f"# not expressible for systemd: argument {bad[0]!r} has whitespace, a quote or a backslash\n"
        else:
            text = head + f"SWARM_ARGS='{' '.join(p.args)}'\n"
        out.append(File(f"{p.role}-{p.id}.env", text))
        if p.is_router and sum(q.is_router for q in procs) == 1:
            out.append(File("router.env", text))
    return out
