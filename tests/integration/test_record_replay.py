"""`swarm record` and `swarm replay` as real processes over real routers: the file read back with
the mcap package's own reader, schema by schema; a replay into a fresh router gives the same
samples in the same order; a killed recorder's file is readable up to its last flush; bad files
give one line and exit 1."""

from __future__ import annotations

import json
import math
import signal
import threading
from collections.abc import Callable
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zenoh
from mcap.reader import make_reader

from swarm.core.messages import MSGPACK, PoseGlobal, Viz, VizItem
from swarm.core.schema import encode, pack
from swarm.core.sim_messages import CameraFrame
from swarm.core.testing import SwarmProcess, free_port, open_client, swarm_cli, wait_until
from swarm.recording.run_reader import RunReader

T0 = 1_700_000_000_000_000_000


def router(spawn: Callable[..., SwarmProcess]) -> str:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint, name="router")
    return endpoint


def samples_to_send() -> list[tuple[str, bytes | None, str]]:
    """(key, payload or None for a delete, encoding): poses, a camera frame, a frame of another
    shape, text, msgpack with a NaN (no JSON for it), a delete."""
    rng = np.random.default_rng(3)
    frame = np.zeros((48, 64), dtype=np.uint8)
    frame[10:20, 30:40] = 200
    frame += rng.integers(0, 8, frame.shape, dtype=np.uint8)
    out: list[tuple[str, bytes | None, str]] = []
    for i in range(40):
        pose = PoseGlobal(t=T0 + i * 10_000_000, x=0.01 * i, y=-0.5 + i / 7, theta=math.sin(i), seq=i,
                          cov=[1e-4 * (i + 1)] * 9)
        out.append((f"swarm/robot/r{i % 3 + 1}/pose/global", encode(pose), MSGPACK))
    out.append(("swarm/sim/camera/r1", encode(CameraFrame(t=T0, seq=7, width=64, height=48, encoding="mono8",
                                                           data=frame.tobytes())), MSGPACK))
    colour = rng.integers(0, 255, (8, 8, 3), dtype=np.uint8)
    out.append(("swarm/sim/overhead/o1", encode(CameraFrame(t=T0, seq=1, width=8, height=8, encoding="bgr8",
                                                             data=colour.tobytes())), MSGPACK))
    out.append(("swarm/robot/r1/viz/path", encode(Viz(t=T0, frame="robot", items=[
        VizItem(wkt="LINESTRING (0 0, 0.5 0.2)"), VizItem(wkt="POINT (0.3 0.1)")])), MSGPACK))
    out.append(("swarm/robot/r1/log", b"plain text, not msgpack", "text/plain"))
    out.append(("swarm/robot/r2/odom", pack({"t": T0, "x": float("nan")}), MSGPACK))
    out.append(("swarm/robot/r3/pose/global", None, MSGPACK))
    return out


def publish_all(session: zenoh.Session, items: list[tuple[str, bytes | None, str]]) -> None:
    pubs: dict[str, zenoh.Publisher] = {}
    for key, payload, encoding in items:
        if key not in pubs:
            pubs[key] = session.declare_publisher(key, encoding=zenoh.Encoding(encoding),
                                                  congestion_control=zenoh.CongestionControl.BLOCK)
            wait_until(lambda p=pubs[key]: p.matching_status.matching, 10.0, f"a subscriber to {key}")
        if payload is None:
            pubs[key].delete()
        else:
            pubs[key].put(payload)
    for pub in pubs.values():
        pub.undeclare()


@pytest.fixture
def recorded(spawn: Callable[..., SwarmProcess], tmp_path: Path) -> tuple[Path, list[tuple[str, bytes | None, str]]]:
    """A run recorded by `swarm record` from a router that carried ``samples_to_send``."""
    endpoint = router(spawn)
    items = samples_to_send()
    out = tmp_path / "run.mcap"
    rec = spawn("record", "-o", str(out), "--count", str(len(items)), "--connect", endpoint, name="record")
    with open_client(endpoint) as session:
        publish_all(session, items)
    assert rec.proc.wait(20) == 0, rec.output()
    assert f"recorded {len(items)} samples" in rec.output()
    return out, items


@pytest.mark.system
def test_the_file_opens_in_the_mcap_reader_schema_by_schema(recorded: tuple[Path, list]) -> None:
    path, items = recorded
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        # every sample, and beside them the 3D panel's: a frame transform per global pose, a scene per viz
        assert summary.statistics.message_count == len(items) + 40 + 1
        schemas = {s.name: s for s in summary.schemas.values()}
        assert {"swarm.PoseGlobal", "foxglove.RawImage"} <= set(schemas)
        pose_schema = json.loads(schemas["swarm.PoseGlobal"].data)
        assert pose_schema["type"] == "object" and {"t", "x", "y", "theta", "_v"} <= set(pose_schema["properties"])
        image_schema = json.loads(schemas["foxglove.RawImage"].data)
        assert {"timestamp", "frame_id", "width", "height", "encoding", "step", "data"} <= set(
            image_schema["properties"])
        assert schemas["foxglove.FrameTransform"].encoding == schemas["foxglove.SceneUpdate"].encoding == "protobuf"
        poses = images = verbatim = deletes = other = 0
        derived: dict[str, list[bytes]] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert message.log_time >= message.publish_time or channel.message_encoding != "json"
            if channel.metadata.get("derived") == "foxglove":
                assert schema is not None and channel.message_encoding == "protobuf"
                derived.setdefault(f"{channel.topic} {schema.name}", []).append(message.data)
            elif schema is not None and schema.name == "swarm.Viz":
                other += 1
            elif schema is not None and schema.name == "swarm.PoseGlobal":
                doc = json.loads(message.data)  # plain JSON that the schema describes
                assert set(doc) <= set(pose_schema["properties"])
                assert message.publish_time == doc["t"]  # the capture time
                poses += 1
            elif schema is not None and schema.name == "foxglove.RawImage":
                doc = json.loads(message.data)
                assert doc["step"] == doc["width"] * (3 if doc["encoding"] == "bgr8" else 1)
                assert doc["frame_id"] == channel.topic
                assert doc["timestamp"] == {"sec": T0 // 10**9, "nsec": T0 % 10**9}
                images += 1
            elif channel.metadata["sample"] == "delete":
                deletes += 1
            else:
                assert channel.message_encoding != "json" and schema is None
                verbatim += 1
    assert (poses, images, verbatim, deletes, other) == (40, 2, 2, 1, 1)
    assert sorted((k, len(v)) for k, v in derived.items()) == [
        ("/tf foxglove.FrameTransform", 40), ("swarm/robot/r1/viz/path/scene foxglove.SceneUpdate", 1)]
    assert all(b"G" in d and b"r" in d for d in derived["/tf foxglove.FrameTransform"])  # parent G, child r1..r3
    assert b"r1/path/0" in derived["swarm/robot/r1/viz/path/scene foxglove.SceneUpdate"][0]  # the entities' ids


@pytest.mark.system
def test_a_replay_gives_the_same_samples_in_the_same_order(spawn: Callable[..., SwarmProcess],
                                                           recorded: tuple[Path, list]) -> None:
    path, items = recorded
    endpoint = router(spawn)  # a fresh router
    got: list[tuple[str, bytes | None, str]] = []
    lock = threading.Lock()

    def on_sample(s: zenoh.Sample) -> None:
        with lock:
            got.append((str(s.key_expr), None if s.kind == zenoh.SampleKind.DELETE else s.payload.to_bytes(),
                        str(s.encoding)))

    with open_client(endpoint) as session:
        session.declare_subscriber("swarm/**", on_sample)
        done = swarm_cli("replay", str(path), "--rate", "0", "--connect", endpoint)
        assert done.returncode == 0, done.stderr
        wait_until(lambda: len(got) >= len(items), 10.0, "every replayed sample")
    assert [(k, p) for k, p, _ in got] == [(k, p) for k, p, _ in items]
    assert [e.split(";")[0] for _, p, e in got if p is not None] == [e for _, p, e in items if p is not None]
    # the camera frame came back byte for byte through its PNG
    frame = msgpack.unpackb(got[40][1])
    assert frame["encoding"] == "mono8" and len(frame["data"]) == 64 * 48


@pytest.mark.system
def test_a_killed_recorder_leaves_a_file_readable_to_its_last_flush(spawn: Callable[..., SwarmProcess],
                                                                    tmp_path: Path) -> None:
    endpoint = router(spawn)
    out = tmp_path / "killed.mcap"
    rec = spawn("record", "-o", str(out), "--connect", endpoint, name="record")
    items = samples_to_send()[:40]
    with open_client(endpoint) as session:
        publish_all(session, items)

        def flushed() -> int:
            reader = RunReader(out)
            return len(list(reader.samples()))
        wait_until(lambda: out.exists() and out.stat().st_size > 0 and flushed() == len(items), 10.0,
                   "the samples flushed to the file")
    rec.stop(signal.SIGKILL)
    reader = RunReader(out)
    back = list(reader.samples())
    assert reader.truncated  # no summary: the recorder never finished the file
    assert [(s.key, s.payload) for s in back] == [(k, p) for k, p, _ in items]


def test_bad_files_give_one_line_and_exit_1(tmp_path: Path) -> None:
    (tmp_path / "empty.mcap").write_bytes(b"")
    (tmp_path / "text.mcap").write_text("not a recording at all\n")
    for name, why in [("empty.mcap", "empty file"), ("text.mcap", "not an MCAP file"), ("absent.mcap", "no such")]:
        done = swarm_cli("replay", str(tmp_path / name), "--connect", "tcp/127.0.0.1:9")
        assert done.returncode == 1
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and why in lines[0], done.stderr
