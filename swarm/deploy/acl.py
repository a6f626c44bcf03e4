"""Who may do what: the routers' zenoh ``access_control`` section, built from a deployment.

Pure. The model is default-deny, enforced on every router for the sessions connected to it:

- each principal may *read* only what its role reads (``Grants.read``: the keys it subscribes to;
  ``Grants.watch``: the liveliness it watches), so a robot's credentials get no other robot's
  commands, camera frames or truth; only operators read everything. Every principal may send
  queries to the queryables that only answer (``ANSWERS``: ``state``, ``beacon/*``,
  ``robot/*/site``, every status), and be *delivered* what it was allowed to ask for (egress:
  samples, replies, queries for its queryables, tokens);
- only operators may query the rest: the state-changing queryables (``robot/{id}/site/learn``,
  ``sim/lighting``, ``navigator/{id}/beacon`` and ``/plan``, which a robot, the sim and a navigator serve)
  and any key at all;
- each principal may *write* (ingress ``put``/``delete``), *serve* (``declare_queryable``/``reply``)
  and hold *tokens* (``liveliness_token``) only on its own keys (``grants``): only operators put on
  ``robot/*/cmd``; only navigators on ``robot/*/pose/global`` and each on its own ``beacon/{id}``, and serve
  ``state`` and their own ``navigator/{id}/served``; each robot on its own ``robot/{id}/...`` and
  ``sim/wheels/{id}``; each observer on
  ``observer/{id}/...`` (and on ``cmd`` only when the deployment says ``command: true``); each
  host's ``swarm up`` serves ``host/{name}/status`` and holds ``alive/host/{name}``;
- linked routers may do everything: each router enforces the rules on its own sessions.

Liveliness message types are listed explicitly in every rule (an upstream zenoh report
had a token pass a deny-all rule). Zenoh matches a rule only when its key expression *includes*
the message's, so the wildcards below are chosen to include what the daemons declare.

Principals are matched by username (password mode) or certificate common name (mtls), and linked
routers (mtls only: the deployment's schema refuses links in password mode, where usrpwd would
leave the opening side its peer's zenoh id alone) by both their common name and zenoh id.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

from swarm.deploy.model import Deployment, Observer, principal

READ = ["declare_subscriber"]
WATCH = ["declare_liveliness_subscriber", "liveliness_query"]
# the queryables that only answer (no state changes): anyone may ask them; the others (a robot's
# site learning, the sim's lighting) change state, and only an operator may query them
ANSWERS = ("state", "beacon/*", "robot/*/site", "*/*/status", "navigator/*/served")
ALL = ["put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
       "liveliness_token", "declare_liveliness_subscriber", "liveliness_query"]


@dataclass(frozen=True)
class Grants:
    """Key expressions (below the prefix) one principal may write, serve, hold tokens on, subscribe
    to (``read``) and watch the liveliness of (``watch``)."""

    put: tuple[str, ...] = ()
    serve: tuple[str, ...] = ()
    token: tuple[str, ...] = ()
    read: tuple[str, ...] = ()
    watch: tuple[str, ...] = ()


def grants(dep: Deployment, role: str, id_: str) -> Grants:
    """What principal ``role``/``id_`` may write, serve and declare (keys below the prefix)."""
    if role == "robot":  # it serves its place recognition, and site learning (which only operators ask)
        return Grants(put=(f"robot/{id_}/pose/beacon", f"robot/{id_}/pose/beacon/*", f"robot/{id_}/pose/site",
                           f"robot/{id_}/odom", f"robot/{id_}/log", f"robot/{id_}/ack", f"robot/{id_}/task",
                           f"robot/{id_}/viz/*", f"robot/{id_}/symbol/*", f"sim/wheels/{id_}"),
                      serve=(f"robot/{id_}/status", f"robot/{id_}/site", f"robot/{id_}/site/learn"),
                      token=(f"alive/robot/{id_}",),
                      # its commands, the beacons, its neighbours' poses, its own simulated hardware
                      read=(f"robot/{id_}/cmd", "beacon/*", "robot/*/pose/beacon", "navigator/*/recall",
                            f"sim/camera/{id_}", f"sim/encoders/{id_}"))
    if role == "navigator":  # it announces and serves its own beacon only; a mobile one drives its own body
        nav = next(n for n in dep.navigators if n.id == id_)
        overrides = dict(nav.config)
        mobile = (f"sim/wheels/{id_}",) if overrides.get("motion.kind") == "sim" else ()
        projector = (f"sim/projector/{id_}",) if overrides.get("projector.output") == "sim" else ()
        beacon_key = overrides.get("pose_key") == "beacon"
        poses = f"robot/*/pose/beacon/{nav.beacon_id}" if beacon_key else "robot/*/pose/beacon"
        return Grants(put=("robot/*/pose/global", f"beacon/{nav.beacon_id}", f"navigator/{id_}/viz/*",
                           f"navigator/{id_}/recall", *mobile,
                           *projector),
                      serve=("state", f"beacon/{nav.beacon_id}", f"navigator/{id_}/status", f"navigator/{id_}/beacon",
                             f"navigator/{id_}/plan", f"navigator/{id_}/served"),
                      token=(f"alive/navigator/{id_}",),
                      # the robots' poses (every robot's, or its own beacon's: pose_key), their tasks,
                      # its body's encoders and external fix in the sim; which robots are alive
                      read=(poses, "robot/*/task", f"sim/encoders/{id_}", f"sim/truth/{id_}"),
                      watch=("alive/robot/*",))
    if role == "observer":
        obs = next(o for o in dep.observers if o.id == id_)
        cmd = ("robot/*/cmd",) if isinstance(obs, Observer) and obs.command else ()
        # its camera (the sim's), what robots publish about themselves for the page, their acks
        return Grants(put=(f"observer/{id_}/track/*", *cmd), serve=(f"observer/{id_}/status",),
                      token=(f"alive/observer/{id_}",),
                      read=(f"sim/overhead/{id_}", "robot/*/odom", "robot/*/viz/*", "robot/*/symbol/*",
                            "robot/*/log", "robot/*/ack", "navigator/*/viz/*"))
    if role == "sim":
        return Grants(put=("sim/truth/*", "sim/camera/*", "sim/encoders/*", "sim/overhead/*"),
                      serve=(f"sim/{id_}/status", "sim/lighting"), token=(f"alive/sim/{id_}",),
                      read=("sim/wheels/*", "sim/projector/*"))
    if role == "operator":  # reads and watches everything (swarm echo, ls, ps; the acks of swarm send)
        return Grants(put=("robot/*/cmd",), read=("**",), watch=("**",))
    if role == "host":  # a host's swarm up, for swarm ps: it watches every daemon's liveliness
        return Grants(serve=(f"host/{id_}/status",), token=(f"alive/host/{id_}",), watch=("alive/**",))
    raise ValueError(f"no grants for role {role!r}")


def router_zid(router_id: str) -> str:
    """A fixed zenoh id for router ``router_id`` (16 hex digits, never starting with 0)."""
    digest = hashlib.sha256(f"swarm-router/{router_id}".encode()).hexdigest()[:16]
    return ("1" + digest[1:]) if digest[0] == "0" else digest


def linked(dep: Deployment, router_id: str) -> tuple[list[str], list[str]]:
    """(routers ``router_id`` connects to, routers that connect to it)."""
    out = list(dep.router(router_id).links)
    into = [r.id for r in dep.routers if router_id in r.links]
    return out, into


def _subject(dep: Deployment, sid: str, name: str, zid: str | None = None) -> dict[str, Any]:
    s: dict[str, Any] = {"id": sid, "cert_common_names" if dep.security.mode == "mtls" else "usernames": [name]}
    if zid is not None:
        s["zids"] = [zid]
    return s


def access_control(dep: Deployment, router_id: str) -> dict[str, Any]:
    """The ``access_control`` config section of router ``router_id``."""
    p = dep.prefix
    rules: list[dict[str, Any]] = [
        {"id": "ask", "permission": "allow", "flows": ["ingress"], "messages": ["query"],
         "key_exprs": [f"{p}/{k}" for k in ANSWERS]},
        {"id": "ask-all", "permission": "allow", "flows": ["ingress"], "messages": ["query"], "key_exprs": [f"{p}/**"]},
        {"id": "deliver", "permission": "allow", "flows": ["egress"], "messages": ALL, "key_exprs": [f"{p}/**"]},
        {"id": "link", "permission": "allow", "flows": ["ingress", "egress"], "messages": ALL,
         "key_exprs": [f"{p}/**"]},
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for role, device in dep.devices():
        name = principal(role, device.id)
        g = grants(dep, role, device.id)
        own = []
        for kind, messages, keys in (("put", ["put", "delete"], g.put),
                                     ("serve", ["declare_queryable", "reply"], g.serve),
                                     ("token", ["liveliness_token"], g.token),
                                     ("read", READ, g.read), ("watch", WATCH, g.watch)):
            if keys:
                rid = f"{kind}:{name}"
                rules.append({"id": rid, "permission": "allow", "flows": ["ingress"], "messages": messages,
                              "key_exprs": [f"{p}/{k}" for k in keys]})
                own.append(rid)
        subjects.append(_subject(dep, name, name))
        ask = "ask-all" if role == "operator" else "ask"  # state-changing queries: the operator's alone
        policies.append({"rules": [ask, "deliver", *own], "subjects": [name]})
    out, into = linked(dep, router_id)
    link_subjects = []
    for rid in sorted(set(out) | set(into)):  # links exist in mtls only (swarm.deploy.schema)
        name = principal("router", rid)
        subjects.append(_subject(dep, name, name, router_zid(rid)))
        link_subjects.append(name)
    if link_subjects:
        policies.append({"rules": ["link"], "subjects": link_subjects})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}
