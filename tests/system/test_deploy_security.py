"""Security enforced on the router of a real `swarm up FILE --host lab` (router, sim, navigator, two
idle robots), in password mode (over tcp/ and over server-authenticated tls/) and in mutual-TLS mode.

Unauthorised sessions (no credentials, a wrong password, a certificate from another CA) cannot
even connect; a robot's own credentials used to command another robot, publish its poses, move
the beacon, answer for `state` or claim a navigator's liveliness token are all dropped by the
router: the commanded robot never moves (sim truth) and the served state never changes. The
operator's credentials do command it (the control that shows the test can see a move). A robot's
credentials read only what a robot reads: not another robot's camera frames or commands.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
import zenoh

from robot.sites import store
from swarm.core.keys import Keys
from swarm.core.messages import Beacon, Command, PoseBeacon, PoseGlobal
from swarm.core.schema import decode, encode
from swarm.core.sim_messages import Truth
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_json, open_config, swarm_cli, wait_until

pytestmark = pytest.mark.system
KEYS = Keys()
SENTINEL = 7.77  # an x no real pose has: any served value near it came from the attacker


@dataclass
class Lab:
    mode: str
    endpoint: str
    root: Path
    config: Path  # the rendered configs
    up: SwarmProcess
    operator: zenoh.Session

    def conf(self, principal: str) -> dict[str, Any]:
        return json.loads((self.config / f"{principal}.json5").read_text().split("\n", 1)[1])


def open_conf(conf: dict[str, Any]) -> zenoh.Session:
    return open_config(conf, timeout=0.0)  # one attempt: a refusal must show at once


def refused(conf: dict[str, Any]) -> bool:
    try:
        session = open_conf(conf)
    except Exception:
        return True
    session.close()
    return False


def write_deployment(root: Path, mode: str, port: int) -> Path:
    proto = "tcp" if mode == "password" else "tls"
    device = {"host": "lab", "router": "main"}
    security = {"password": {"mode": "password", "passwords": "passwords.yaml"},
                "password-tls": {"mode": "password", "passwords": "passwords.yaml", "certs": "certs"},
                "mtls": {"mode": "mtls", "certs": "certs"}}[mode]
    doc = {
        "security": security,
        "hosts": [{"name": "lab", "address": "127.0.0.1"}],
        "routers": [{"id": "main", "host": "lab", "listen": [f"{proto}/127.0.0.1:{port}"]}],
        "sims": [{"id": "sim", **device, "config": {"scene.fixtures": True}}],  # lamps to switch
        "navigators": [{"id": "n1", **device}],
        "robots": [{"id": rid, **device, "camera": "sim", "serial": "sim", "behaviour": "idle",
                    "config": {"sites.map": str(root / f"sites-{rid}")}} for rid in ("r1", "r2")],
        "operators": [{"id": "op", **device}],
    }
    path = root / "lab.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="module", params=["password", "password-tls", "mtls"])
def lab(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Lab]:
    mode: str = request.param
    root = tmp_path_factory.mktemp(f"sec-{mode}")
    port = free_port()
    path = write_deployment(root, mode, port)
    makers = ([("deploy", "passwords", str(path))] if mode.startswith("password") else []) + \
        ([("certs", str(path), "--out", str(root / "certs"))] if mode != "password" else [])
    for args in makers:
        made = swarm_cli(*args)
        assert made.returncode == 0, made.stderr
    if mode == "mtls":  # a second, unrelated CA with certificates of the same names
        other = swarm_cli("certs", str(path), "--out", str(root / "other-ca"))
        assert other.returncode == 0, other.stderr
    up = SwarmProcess(["up", str(path), "--host", "lab", "--log-dir", str(root / "logs")], root / "up.log")
    config = root / "logs" / "config"
    operator = None
    try:
        wait_until(lambda: (config / "operator-op.json5").is_file(), 20.0, "the rendered configs")
        conf = json.loads((config / "operator-op.json5").read_text().split("\n", 1)[1])

        def connect() -> zenoh.Session | None:
            try:
                return open_conf(conf)
            except Exception:
                return None

        operator = wait_until(connect, 20.0, "an operator session")
        yield Lab(mode, f"{'tcp' if mode == 'password' else 'tls'}/127.0.0.1:{port}", root, config, up, operator)
    finally:
        if operator is not None:
            operator.close()
        up.stop()
        print(f"===== swarm up ({mode})\n{up.output()[-5000:]}")
        for log in sorted((root / "logs").glob("*.log")):
            print(f"===== {log.name}\n{log.read_text()[-1500:]}")


def state(session: zenoh.Session) -> list[dict[str, Any]]:
    return get_json(session, f"{KEYS.state()}?format=json")


def both_localized(lab: Lab) -> bool:
    replies = state(lab.operator)
    robots = replies[0].get("robots", {}) if replies else {}
    return all(r in robots and robots[r]["x"] is not None and not robots[r]["lost"] for r in ("r1", "r2"))


class Truth2(SampleRecorder[Truth]):
    """r2's sim truth as it comes."""

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session, KEYS.sim_truth("r2"), Truth, keys=KEYS)

    def since(self, t_ns: int) -> list[Truth]:
        return [m for m in self.values() if m.t >= t_ns]

    def moved(self, t_ns: int) -> float:
        seq = self.since(t_ns)
        return max((math.hypot(m.x - seq[0].x, m.y - seq[0].y) for m in seq), default=0.0)


def test_sessions_without_valid_credentials_are_refused(lab: Lab) -> None:
    wait_until(lambda: both_localized(lab), 40.0, "r1 and r2 localized")
    bare = json.loads(json.dumps(lab.conf("robot-r1")))
    bare.pop("transport")
    assert refused(bare), "a session with no credentials connected"
    if lab.mode.startswith("password"):
        wrong = lab.conf("robot-r1")
        wrong["transport"]["auth"]["usrpwd"]["password"] = "not-the-password"
        assert refused(wrong), "a wrong password connected"
        unknown = lab.conf("robot-r1")
        unknown["transport"]["auth"]["usrpwd"]["user"] = "robot-r9"
        assert refused(unknown), "an unknown user connected"
        if lab.mode == "password-tls":  # the client checks the router's certificate against the lab's CA
            other = lab.conf("robot-r1")
            other["transport"]["link"]["tls"]["root_ca_certificate"] = str(lab.root / "certs" / "robot-r1.pem")
            assert refused(other), "a client trusted a router its CA did not sign"
    else:
        no_cert = lab.conf("robot-r1")
        tls = no_cert["transport"]["link"]["tls"]
        del tls["connect_certificate"], tls["connect_private_key"]
        assert refused(no_cert), "a TLS session with no client certificate connected"
        foreign = lab.conf("robot-r1")
        tls = foreign["transport"]["link"]["tls"]
        tls["connect_certificate"] = str(lab.root / "other-ca" / "robot-r1.pem")
        tls["connect_private_key"] = str(lab.root / "other-ca" / "robot-r1.key")
        assert refused(foreign), "a certificate from another CA connected"
        # and trusting only the other CA, the client refuses our router in turn
        foreign["transport"]["link"]["tls"]["root_ca_certificate"] = str(lab.root / "other-ca" / "ca.pem")
        assert refused(foreign)


def test_a_robots_credentials_cannot_command_another_robot_or_change_state(lab: Lab) -> None:
    wait_until(lambda: both_localized(lab), 40.0, "r1 and r2 localized")
    truth = Truth2(lab.operator)
    seen_global: list[float] = []
    sub = lab.operator.declare_subscriber(KEYS.robot_pose_global("r2"), lambda s: seen_global.append(
        decode(PoseGlobal, s.payload.to_bytes(), KEYS.robot_pose_global("r2")).x))
    beacon_before = get_json(lab.operator, f"{KEYS.beacon('b1')}?format=json")
    attacker = open_conf(lab.conf("robot-r1"))  # r1's real credentials
    fake_state = attacker.declare_queryable(KEYS.state(), lambda q: q.reply(KEYS.state(), b'{"robots": {}}'))
    token = attacker.liveliness().declare_token(KEYS.alive("navigator", "evil"))
    served: list[list[dict[str, Any]]] = []
    try:
        wait_until(lambda: len(truth.since(0)) > 5, 5.0, "r2's truth")
        start = time.time_ns()
        end = time.monotonic() + 1.5
        while time.monotonic() < end:  # the attack: 20 Hz for 1.5 s
            now = time.time_ns()
            attacker.put(KEYS.robot_cmd("r2"), encode(Command(t=now, kind="velocity", v=0.1, w=1.0)))
            attacker.put(KEYS.robot_cmd("r2"), encode(Command(t=now, kind="waypoint", x=1.0, y=0.0, frame="robot")))
            attacker.put(KEYS.robot_pose_global("r2"), encode(PoseGlobal(t=now, x=SENTINEL, y=SENTINEL, theta=0.0)))
            attacker.put(KEYS.robot_pose_beacon("r2"), encode(PoseBeacon(t=now, beacon="b1", x=SENTINEL, y=0.0,
                                                                         theta=0.0, q=1.0, seq=10**6)))
            attacker.put(KEYS.beacon("b1"), encode(Beacon(t=now, ceiling=2.7, a=0.45, b=0.3, r=0.04,
                                                          pose=[SENTINEL, SENTINEL, 0.0])))
            served.append(state(lab.operator))
            time.sleep(0.05)  # the attack's rate (20 Hz), not a synchronisation; state answers 200/s at most
        sent_until = time.time_ns()
        # r2 would have moved within its command timeout (0.3 s): watch truth 0.6 s past the last send
        wait_until(lambda: bool(truth.since(sent_until + int(0.6e9))), 5.0, "r2's truth after the attack")
        moved = truth.moved(start)
        assert moved < 1e-6, f"r2 moved {moved:.4f} m under another robot's commands"
        listed = {str(r.ok.key_expr) for r in lab.operator.liveliness().get("swarm/alive/**", timeout=1.0) if r.ok}
        assert KEYS.alive("navigator", "evil") not in listed and KEYS.alive("robot", "r2") in listed
        served.append(state(lab.operator))
    finally:
        token.undeclare()
        fake_state.undeclare()
        attacker.close()
        sub.undeclare()
        truth.close()
    assert served and all(len(replies) == 1 and replies[0]["navigator"] == "n1" for replies in served), \
        "swarm/state answered by someone other than the navigator"
    for replies in served:
        r2 = replies[0]["robots"]["r2"]
        assert abs(r2["x"] - SENTINEL) > 1.0, "a forged pose reached the served state"
    assert not [x for x in seen_global if abs(x - SENTINEL) < 0.01], "a forged global pose was delivered"
    assert get_json(lab.operator, f"{KEYS.beacon('b1')}?format=json")[0]["pose"] == beacon_before[0]["pose"]


def test_the_operator_can_command(lab: Lab) -> None:
    wait_until(lambda: both_localized(lab), 40.0, "r1 and r2 localized")
    truth = Truth2(lab.operator)
    pub = lab.operator.declare_publisher(KEYS.robot_cmd("r2"))
    try:
        start = time.time_ns()
        deadline = time.monotonic() + 5.0

        def moving() -> bool:
            pub.put(encode(Command(t=time.time_ns(), kind="velocity", v=0.05, w=0.5)))
            return truth.moved(start) > 0.01

        while not moving():
            assert time.monotonic() < deadline, "r2 did not move under the operator's velocity commands"
            time.sleep(0.1)  # the command rate (10 Hz), not a synchronisation
        pub.put(encode(Command(t=time.time_ns(), kind="stop")))
        pub.put(encode(Command(t=time.time_ns(), kind="resume")))
    finally:
        pub.undeclare()
        truth.close()


def replies(session: zenoh.Session, selector: str) -> list[zenoh.Reply]:
    return list(session.get(selector, timeout=2.0))


def test_state_changing_queries_are_the_operators_alone(lab: Lab) -> None:
    """Site learning and the sim's lighting are queries that change state: they work for the
    operator in this security mode, and a robot's credentials get no answer and change nothing;
    the queries that only answer (state, a robot's site) stay open to every principal."""
    wait_until(lambda: both_localized(lab), 40.0, "r1 and r2 localized")
    robot = open_conf(lab.conf("robot-r2"))
    try:
        assert not replies(robot, f"{KEYS.robot_site_learn('r1')}?name=stolen")  # refused at the router
        assert not replies(robot, f"{KEYS.sim_lighting()}?set=C5")
        assert replies(robot, f"{KEYS.state()}?format=json") and replies(robot, KEYS.robot_site("r1"))
        learned = [r for r in replies(lab.operator, f"{KEYS.robot_site_learn('r1')}?name=here") if r.ok]
        assert learned, "the operator's site learning got no answer"
        assert sorted(store.load(lab.root / "sites-r1").sites) == ["here"]  # and never "stolen"
        lit = [r for r in replies(lab.operator, f"{KEYS.sim_lighting()}?set=C3") if r.ok]
        assert lit and b"C3" in lit[0].ok.payload.to_bytes()

        def lit_now() -> bytes:  # the sim takes a new lighting at its next tick
            now = [r for r in replies(lab.operator, KEYS.sim_lighting()) if r.ok]
            return now[0].ok.payload.to_bytes() if now else b""

        assert b"C3" in wait_until(lambda: b"C3" in lit_now() and lit_now(), 5.0, "the sim lit as C3")
        assert b"C5" not in lit_now()  # the robot's C5 never took
    finally:
        robot.close()


def test_a_robots_credentials_read_only_what_a_robot_reads(lab: Lab) -> None:
    """r1's credentials subscribe to its own camera frames, but another robot's frames, commands and
    the sim's truth never reach them; the operator's subscriptions to the same keys get them."""
    wait_until(lambda: both_localized(lab), 40.0, "r1 and r2 localized")
    robot = open_conf(lab.conf("robot-r1"))
    got: dict[str, list[int]] = {"own camera": [], "r2 camera": [], "r2 cmd": [], "r2 truth": []}
    watched = {"own camera": KEYS.sim_camera("r1"), "r2 camera": KEYS.sim_camera("r2"),
               "r2 cmd": KEYS.robot_cmd("r2"), "r2 truth": KEYS.sim_truth("r2")}
    subs = [robot.declare_subscriber(key, lambda s, what=what: got[what].append(len(s.payload.to_bytes())))
            for what, key in watched.items()]
    operator_saw: list[int] = []
    control = lab.operator.declare_subscriber(KEYS.sim_camera("r2"), lambda s: operator_saw.append(1))
    pub = lab.operator.declare_publisher(KEYS.robot_cmd("r2"))
    try:
        def both_saw_frames() -> bool:
            pub.put(encode(Command(t=time.time_ns(), kind="resume")))  # harmless: r2 is idle
            return len(got["own camera"]) >= 3 and len(operator_saw) >= 3

        wait_until(both_saw_frames, 10.0, "camera frames at r1's own and the operator's subscribers")
        assert got["r2 camera"] == [] and got["r2 cmd"] == [] and got["r2 truth"] == [], \
            {k: len(v) for k, v in got.items()}
    finally:
        pub.undeclare()
        control.undeclare()
        for sub in subs:
            sub.undeclare()
        robot.close()
