"""`swarm foxglove` as a real process between a real router and a real WebSocket client speaking
Foxglove's protocol: the client sees a pose's key advertised with its schema, subscribes, and
reads the pose, then a robot's WKT as a scene update; beyond loopback without TLS the bridge
refuses to start."""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Callable

import pytest
import zenoh
from websockets.sync.client import connect

from swarm.core.messages import MSGPACK, PoseGlobal, Viz, VizItem
from swarm.core.schema import encode
from swarm.core.testing import SwarmProcess, free_port, listening, open_client, swarm_cli, wait_until

KEY = "swarm/robot/r1/pose/global"
VIZ_KEY = "swarm/robot/r1/viz/plan"
MESSAGE_DATA = 0x01  # the server's binary opcode for a message


@pytest.mark.system
def test_a_websocket_client_reads_a_pose(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint, name="router")
    port = free_port()
    bridge = spawn("foxglove", "--connect", endpoint, "--port", str(port), "swarm/robot/**", name="foxglove")
    wait_until(lambda: listening(port), 20.0, "the bridge's WebSocket")
    with open_client(endpoint) as session:
        pub = session.declare_publisher(KEY, encoding=zenoh.Encoding(MSGPACK))  # as every daemon publishes
        wait_until(lambda: pub.matching_status.matching, 10.0, "the bridge subscribed")
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],  # type: ignore[list-item]
                     open_timeout=10) as ws:
            channel = None
            deadline = time.monotonic() + 15.0
            seq = 0
            while channel is None and time.monotonic() < deadline:
                seq += 1  # the key's channel is made by its first sample: publish until it is advertised
                pub.put(encode(PoseGlobal(t=time.time_ns(), x=1.25, y=-0.5, theta=0.5, seq=seq)))
                try:
                    message = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(message, str):
                    doc = json.loads(message)
                    if doc.get("op") == "advertise":
                        channel = next((c for c in doc["channels"] if c["topic"] == KEY), None)
            assert channel is not None, "the pose's key was never advertised"
            assert channel["encoding"] == "json" and channel["schemaName"] == "swarm.PoseGlobal"
            assert "theta" in json.loads(channel["schema"])["properties"]
            pose = None
            asked = 0.0
            while pose is None and time.monotonic() < deadline:
                if time.monotonic() - asked > 1.0:
                    # (again after a second: on a loaded machine the server has been seen to answer a
                    # subscribe sent right after the advertisement with "unknown channel")
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
                    asked = time.monotonic()
                seq += 1
                pub.put(encode(PoseGlobal(t=time.time_ns(), x=1.25, y=-0.5, theta=0.5, seq=seq)))
                try:
                    message = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(message, bytes) and message[0] == MESSAGE_DATA:
                    sub_id, _log_time = struct.unpack_from("<IQ", message, 1)
                    assert sub_id == 7
                    pose = json.loads(message[13:])
            assert pose is not None, "no pose came over the WebSocket"
            assert (pose["x"], pose["y"], pose["theta"]) == (1.25, -0.5, 0.5)
            # a robot's WKT comes as a scene update for the 3D panel, beside its JSON
            viz = session.declare_publisher(VIZ_KEY, encoding=zenoh.Encoding(MSGPACK))
            scene, got_scene, asked = None, False, 0.0
            deadline = time.monotonic() + 15.0
            while not got_scene and time.monotonic() < deadline:
                viz.put(encode(Viz(t=time.time_ns(), frame="robot", items=[
                    VizItem(wkt="LINESTRING (0 0, 0.3 0.1)"), VizItem(wkt="POINT (0.2 0.2)")])))
                if scene is not None and time.monotonic() - asked > 1.0:
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 8, "channelId": scene["id"]}]}))
                    asked = time.monotonic()
                try:
                    message = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(message, str) and json.loads(message).get("op") == "advertise":
                    scene = next((c for c in json.loads(message)["channels"] if c["topic"] == VIZ_KEY + "/scene"),
                                 scene)
                elif isinstance(message, bytes) and message[0] == MESSAGE_DATA:
                    got_scene = struct.unpack_from("<I", message, 1)[0] == 8
            assert scene is not None and scene["schemaName"] == "foxglove.SceneUpdate"
            assert got_scene, "no scene update came over the WebSocket"
    assert bridge.proc.poll() is None  # still serving


def test_beyond_loopback_it_needs_tls() -> None:
    done = swarm_cli("foxglove", "--host", "0.0.0.0", "--connect", "tcp/127.0.0.1:9")
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "tls-cert" in lines[0], done.stderr
