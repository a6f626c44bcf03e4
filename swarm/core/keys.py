"""Zenoh key expressions of the contract, built and parsed in one place.

Every key sits under a configurable prefix (``swarm`` by default), so several swarms can share
one zenoh network. Each key is described once, in ``KEY_PATTERNS``, as a template whose
``{name}`` slots are single key chunks; builders and the parser both come from that table.

    >>> keys = Keys("swarm")
    >>> keys.robot_pose_beacon("r1")
    'swarm/robot/r1/pose/beacon'
    >>> keys.parse("swarm/robot/r1/pose/beacon")
    ParsedKey(kind='robot_pose_beacon', ids={'robot': 'r1'})
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field

from swarm.core.errors import KeyExprError

ID_RE = re.compile(r"^[A-Za-z0-9_-]{1,32}$")
LAYER_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
PREFIX_RE = re.compile(r"^[A-Za-z0-9_-]+(/[A-Za-z0-9_-]+)*$")
ROLES = ("robot", "navigator", "observer", "sim", "router", "host")  # host: a supervisor (swarm up)

# kind -> template below the prefix. Slots: {robot} {layer} {beacon} {observer} {role} {id} {navigator}.
KEY_PATTERNS: dict[str, str] = {
    # the contract (docs/keys-and-messages.md)
    "robot_pose_beacon": "robot/{robot}/pose/beacon",
    "robot_pose_global": "robot/{robot}/pose/global",
    "robot_odom": "robot/{robot}/odom",
    "robot_viz": "robot/{robot}/viz/{layer}",
    "robot_symbol": "robot/{robot}/symbol/{layer}",
    "robot_log": "robot/{robot}/log",
    "robot_cmd": "robot/{robot}/cmd",
    "robot_ack": "robot/{robot}/ack",
    "robot_status": "robot/{robot}/status",
    "beacon": "beacon/{beacon}",
    "observer_track": "observer/{observer}/track/{robot}",
    "sim_truth": "sim/truth/{robot}",
    "alive": "alive/{role}/{id}",
    "state": "state",
    # additions: the simulated hardware of each robot, and other daemons' status
    "sim_camera": "sim/camera/{robot}",
    "sim_wheels": "sim/wheels/{robot}",
    "sim_encoders": "sim/encoders/{robot}",
    "sim_overhead": "sim/overhead/{observer}",
    "navigator_status": "navigator/{navigator}/status",
    "observer_status": "observer/{observer}/status",
    "sim_status": "sim/{id}/status",
    "router_status": "router/{id}/status",
    "host_status": "host/{id}/status",
    # additions: place recognition (docs/sites.md) and the simulated lighting
    "robot_site": "robot/{robot}/site",
    "robot_site_learn": "robot/{robot}/site/learn",
    "robot_pose_site": "robot/{robot}/pose/site",  # the pose in G of a robot homed at a site
    "sim_lighting": "sim/lighting",
    # addition: a mobile navigator's projector in the simulator (docs/keys-and-messages.md, "relocation")
    "sim_projector": "sim/projector/{navigator}",
    # addition: a navigator's projected beacon, asked to change size or brightness (docs/navigator.md)
    "navigator_beacon": "navigator/{navigator}/beacon",
    # addition: what a navigator draws on the observer's page (its beacon's effective area), in G
    "navigator_viz": "navigator/{navigator}/viz/{layer}",
    # addition: a mobile navigator's plan, put by an operator
    "navigator_plan": "navigator/{navigator}/plan",
    # addition: a robot's task began or ended (what a navigator waiting for its robots' tasks reads)
    "robot_task": "robot/{robot}/task",
    # addition: the robots a navigator sends back towards its beacon's effective area
    "navigator_recall": "navigator/{navigator}/recall",
    # addition: a robot's beacon-frame pose again, on the key of the beacon it is in (all a navigator
    # subscribes to: docs/navigator.md, "Scale"), and a navigator's own robots for a merged state
    "robot_pose_in": "robot/{robot}/pose/beacon/{beacon}",
    "navigator_served": "navigator/{navigator}/served",
}

_SLOT_RE = re.compile(r"\{(\w+)\}")
PARSED_CACHE = 16384  # keys whose parse is kept (per process: a few per robot)


def check_id(value: str, what: str = "id") -> str:
    """Return ``value`` if it is a valid robot/daemon id, else raise KeyExprError."""
    if not isinstance(value, str) or not ID_RE.fullmatch(value):
        raise KeyExprError(f"invalid {what} {value!r}: must match [A-Za-z0-9_-]{{1,32}}")
    return value


@dataclass(frozen=True)
class ParsedKey:
    """A key of the contract, parsed: its ``kind`` (a name from KEY_PATTERNS) and its slot values."""

    kind: str
    ids: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Keys:
    """Builders and the parser for every key, under ``prefix``."""

    prefix: str = "swarm"

    def __post_init__(self) -> None:
        if not PREFIX_RE.fullmatch(self.prefix):
            raise KeyExprError(
                f"invalid key prefix {self.prefix!r}: chunks of [A-Za-z0-9_-] separated by '/'"
            )

    def build(self, kind: str, **slots: str) -> str:
        """Build the key ``kind`` with its slots; each slot is validated."""
        try:
            template = KEY_PATTERNS[kind]
        except KeyError:
            raise KeyExprError(f"unknown key kind {kind!r}") from None
        names = _SLOT_RE.findall(template)
        if set(names) != set(slots):
            raise KeyExprError(f"key {kind!r} needs slots {names}, got {sorted(slots)}")
        for name, value in slots.items():
            if name == "layer":
                if not isinstance(value, str) or not LAYER_RE.fullmatch(value):
                    raise KeyExprError(f"invalid viz layer {value!r}: must match [A-Za-z0-9_-]{{1,64}}")
            elif name == "role":
                if value not in ROLES:
                    raise KeyExprError(f"invalid role {value!r}: one of {', '.join(ROLES)}")
            else:
                check_id(value, name)
        return f"{self.prefix}/{template.format(**slots)}"

    def pattern(self, kind: str, **slots: str) -> str:
        """A key expression for ``kind`` with every slot not given replaced by ``*``."""
        template = KEY_PATTERNS.get(kind)
        if template is None:
            raise KeyExprError(f"unknown key kind {kind!r}")
        filled = _SLOT_RE.sub(lambda m: slots.get(m.group(1), "*"), template)
        return f"{self.prefix}/{filled}"

    def parse(self, key: str) -> ParsedKey:
        """Parse a concrete key into its kind and slots; raise KeyExprError if it matches none.
        Keys parsed before come from a bounded cache (a navigator parses every pose's key; the
        returned ParsedKey is shared: read it, do not change it)."""
        return _parse_cached(self, key)

    def _parse(self, key: str) -> ParsedKey:
        head = self.prefix + "/"
        if not key.startswith(head):
            raise KeyExprError(f"key {key!r} is not under prefix {self.prefix!r}")
        chunks = key[len(head):].split("/")
        for kind, template in KEY_PATTERNS.items():
            parts = template.split("/")
            if len(parts) != len(chunks):
                continue
            ids: dict[str, str] = {}
            for part, chunk in zip(parts, chunks):
                m = _SLOT_RE.fullmatch(part)
                if m:
                    ids[m.group(1)] = chunk
                elif part != chunk:
                    break
            else:
                try:
                    self.build(kind, **ids)
                except KeyExprError:
                    continue
                return ParsedKey(kind, ids)
        raise KeyExprError(f"key {key!r} is not a key of the contract")

    # Named builders, for readability at call sites.
    def robot_pose_beacon(self, robot: str) -> str:
        return self.build("robot_pose_beacon", robot=robot)

    def robot_pose_in(self, robot: str, beacon: str) -> str:
        return self.build("robot_pose_in", robot=robot, beacon=beacon)

    def navigator_served(self, navigator: str) -> str:
        return self.build("navigator_served", navigator=navigator)

    def robot_pose_global(self, robot: str) -> str:
        return self.build("robot_pose_global", robot=robot)

    def robot_odom(self, robot: str) -> str:
        return self.build("robot_odom", robot=robot)

    def robot_viz(self, robot: str, layer: str) -> str:
        return self.build("robot_viz", robot=robot, layer=layer)

    def robot_symbol(self, robot: str, name: str) -> str:
        return self.build("robot_symbol", robot=robot, layer=name)

    def robot_log(self, robot: str) -> str:
        return self.build("robot_log", robot=robot)

    def robot_cmd(self, robot: str) -> str:
        return self.build("robot_cmd", robot=robot)

    def robot_ack(self, robot: str) -> str:
        return self.build("robot_ack", robot=robot)

    def robot_task(self, robot: str) -> str:
        return self.build("robot_task", robot=robot)

    def navigator_recall(self, navigator: str) -> str:
        return self.build("navigator_recall", navigator=navigator)

    def robot_status(self, robot: str) -> str:
        return self.build("robot_status", robot=robot)

    def beacon(self, beacon: str) -> str:
        return self.build("beacon", beacon=beacon)

    def observer_track(self, observer: str, robot: str) -> str:
        return self.build("observer_track", observer=observer, robot=robot)

    def sim_truth(self, robot: str) -> str:
        return self.build("sim_truth", robot=robot)

    def sim_camera(self, robot: str) -> str:
        return self.build("sim_camera", robot=robot)

    def sim_wheels(self, robot: str) -> str:
        return self.build("sim_wheels", robot=robot)

    def sim_encoders(self, robot: str) -> str:
        return self.build("sim_encoders", robot=robot)

    def sim_overhead(self, observer: str) -> str:
        return self.build("sim_overhead", observer=observer)

    def alive(self, role: str, id: str) -> str:
        return self.build("alive", role=role, id=id)

    def state(self) -> str:
        return self.build("state")

    def observer_status(self, observer: str) -> str:
        return self.build("observer_status", observer=observer)

    def navigator_status(self, navigator: str) -> str:
        return self.build("navigator_status", navigator=navigator)

    def sim_status(self, sim: str) -> str:
        return self.build("sim_status", id=sim)

    def router_status(self, router: str) -> str:
        return self.build("router_status", id=router)

    def host_status(self, host: str) -> str:
        return self.build("host_status", id=host)

    def status(self, role: str, id: str) -> str:
        """The status queryable of a daemon of ``role`` (robot, navigator, observer, sim, router, host)."""
        return {"robot": self.robot_status, "navigator": self.navigator_status, "observer": self.observer_status,
                "sim": self.sim_status, "router": self.router_status, "host": self.host_status}[role](id)

    def robot_site(self, robot: str) -> str:
        return self.build("robot_site", robot=robot)

    def robot_pose_site(self, robot: str) -> str:
        return self.build("robot_pose_site", robot=robot)

    def robot_site_learn(self, robot: str) -> str:
        return self.build("robot_site_learn", robot=robot)

    def sim_lighting(self) -> str:
        return self.build("sim_lighting")

    def navigator_viz(self, navigator: str, layer: str) -> str:
        return self.build("navigator_viz", navigator=navigator, layer=layer)

    def navigator_plan(self, navigator: str) -> str:
        return self.build("navigator_plan", navigator=navigator)

    def navigator_beacon(self, navigator: str) -> str:
        return self.build("navigator_beacon", navigator=navigator)

    def sim_projector(self, navigator: str) -> str:
        return self.build("sim_projector", navigator=navigator)


@functools.lru_cache(maxsize=PARSED_CACHE)
def _parse_cached(keys: Keys, key: str) -> ParsedKey:
    return keys._parse(key)  # a key that does not parse raises, and is not cached
