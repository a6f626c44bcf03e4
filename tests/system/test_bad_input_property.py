"""Property-based bad input (hypothesis) against a running `swarm up`: every subscriber fed
random bytes, random msgpack trees (wrong types, NaN, infinities, non-string keys, huge ints),
valid messages with one field broken or dropped, truncated messages and oversized payloads;
every queryable asked with odd selectors and payloads. Properties: no daemon crashes or stops
answering, and every payload its schema rejects is counted in the status of each daemon that
subscribes to it, exactly once; a payload the schema accepts is used and not counted, but for a
wheel command to a robot the simulator does not have (r9), which the simulator drops and counts."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarm.core.errors import SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import Command, Log, Odom, PoseBeacon, Status, Symbol, Viz, VizItem
from swarm.core.schema import Schema, decode, to_map
from swarm.core.sim_messages import WheelCommand
from swarm.core.testing import SwarmProcess, free_port, get_one, open_client, wait_until

pytestmark = pytest.mark.system
KEYS = Keys()
T = 1_700_000_000_000_000_000

# key -> (its schema, a valid message, the daemons (role, id) that subscribe to it and count drops)
TARGETS: dict[str, tuple[type[Schema], Schema, tuple[tuple[str, str], ...]]] = {
    KEYS.robot_cmd("r1"): (Command, Command(t=T, kind="stop"), (("robot", "r1"),)),
    KEYS.robot_pose_beacon("r9"): (PoseBeacon, PoseBeacon(t=T, beacon="b9", x=0.1, y=0.2, theta=0.3, q=0.5, seq=1),
                                   (("navigator", "n1"), ("robot", "r1"))),
    KEYS.robot_odom("r9"): (Odom, Odom(t=T, x=0.0, y=0.0, theta=0.0, v=0.0, w=0.0), (("observer", "o1"),)),
    KEYS.robot_viz("r9", "junk"): (Viz, Viz(t=T, frame="world", items=[VizItem(wkt="POINT (1 1)")]),
                                   (("observer", "o1"),)),
    KEYS.robot_symbol("r9", "junk"): (Symbol, Symbol(t=T, kind="gauge", values=[0.5]), (("observer", "o1"),)),
    KEYS.robot_log("r9"): (Log, Log(t=T, text="hello"), (("observer", "o1"),)),
    KEYS.sim_wheels("r9"): (WheelCommand, WheelCommand(t=T, left=0.0, right=0.0), (("sim", "sim"),)),
}
DAEMONS = sorted({d for _, _, ds in TARGETS.values() for d in ds})

scalars = st.one_of(st.none(), st.booleans(), st.integers(min_value=-(2**63), max_value=2**64 - 1),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12), st.binary(max_size=12))
trees = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.one_of(st.text(max_size=6), st.integers(-5, 5)), inner, max_size=4)), max_leaves=10)


def pack(value: Any) -> bytes:
    return bytes(msgpack.packb(value, use_bin_type=True))


@st.composite
def payloads(draw: st.DrawFn, valid: Schema) -> bytes:
    base = to_map(valid)
    how = draw(st.sampled_from(["bytes", "tree", "field", "drop", "truncate", "huge", "nan"]))
    if how == "bytes":
        return draw(st.binary(max_size=64))
    if how == "tree":
        return pack(draw(trees))
    if how in ("field", "drop", "nan"):
        name = draw(st.sampled_from(sorted(base)))
        broken = dict(base)
        if how == "drop":
            del broken[name]
        else:
            broken[name] = float("nan") if how == "nan" else draw(trees)
        return pack(broken)
    if how == "truncate":
        whole = pack(base)
        return whole[:draw(st.integers(0, len(whole) - 1))]
    return pack({**base, "pad": "x" * (5 * 1024 * 1024)})  # over every message's size limit


batches = st.lists(st.sampled_from(sorted(TARGETS)).flatmap(
    lambda key: payloads(TARGETS[key][1]).map(lambda p: (key, p))), min_size=10, max_size=30)


@pytest.fixture(scope="module")
def swarm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("badinput")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = SwarmProcess(["up", "--listen", endpoint, "--robots", "1", "--motors", "zenoh", "--http",
                       f"127.0.0.1:{free_port()}", "--log-dir", str(tmp / "logs"), "--quiet"], tmp / "up.log")
    session = open_client(endpoint)
    try:
        wait_until(lambda: all(status(session, d) is not None for d in DAEMONS), 60.0, "every daemon answering")
        pubs = {key: session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK,
                                               reliability=zenoh.Reliability.RELIABLE) for key in TARGETS}
        yield {"session": session, "pubs": pubs, "up": up, "logs": Path(tmp / "logs")}
        for pub in pubs.values():
            pub.undeclare()
    finally:
        session.close()
        code = up.stop(timeout=15.0)
        print(up.output()[-2000:])
    assert code == 0, "swarm up did not stop cleanly after the bad input"


def status(session: zenoh.Session, daemon: tuple[str, str]) -> Status | None:
    return get_one(session, Status, KEYS.status(*daemon))


def drops(session: zenoh.Session) -> dict[tuple[str, str], int]:
    out = {}
    for d in DAEMONS:
        st_ = status(session, d)
        assert st_ is not None, f"{d} stopped answering its status"
        out[d] = st_.counters["bad_input"]
    return out


@settings(max_examples=12, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.data_too_large])
@given(batch=batches)
def test_every_rejected_payload_is_counted_and_nothing_crashes(swarm: dict[str, Any],
                                                               batch: list[tuple[str, bytes]]) -> None:
    session = swarm["session"]
    before = drops(session)
    expected = dict.fromkeys(DAEMONS, 0)
    for key, payload in batch:
        cls, _, subscribers = TARGETS[key]
        try:
            decode(cls, payload, key)
        except SchemaError:
            for d in subscribers:
                expected[d] += 1
        else:
            if key == KEYS.sim_wheels("r9"):
                expected[("sim", "sim")] += 1  # valid, but for no simulated robot
        swarm["pubs"][key].put(payload)

    def counted() -> bool:
        now = drops(session)
        return all(now[d] - before[d] >= expected[d] for d in DAEMONS)

    wait_until(counted, 10.0, f"every rejected payload counted (expected {expected})")
    now = drops(session)
    assert {d: now[d] - before[d] for d in DAEMONS} == expected  # none counted twice, no valid one counted


def test_queryables_survive_odd_selectors_and_payloads(swarm: dict[str, Any]) -> None:
    session = swarm["session"]
    selectors = [f"{KEYS.state()}?format=xml", f"{KEYS.state()}?format=json;format=msgpack", f"{KEYS.state()}?%%%",
                 f"{KEYS.status('navigator', 'n1')}?format=", f"{KEYS.prefix}/**/status?format=json",
                 KEYS.beacon("b1") + "?x=" + "y" * 4000]
    for sel in selectors:
        for payload in (None, b"\xc1", b"\x00" * 100_000):
            replies = list(session.get(sel, payload=payload, timeout=1.0))
            for r in replies:
                if r.ok is not None and "format=json" in sel and sel.endswith("json"):
                    json.loads(r.ok.payload.to_bytes())
    assert all(status(session, d) is not None for d in DAEMONS)
    assert swarm["up"].proc.poll() is None
    log = (swarm["logs"] / "supervisor.log")
    assert not log.exists() or "exited" not in log.read_text()  # nothing crashed and was restarted
