"""Integration test: the robot daemon in-process, on a real zenoh session through a real router,
with a scripted camera (frames rendered by the simulator's renderer) and a recording motor
controller in place of the hardware. Checks what it publishes, and how it obeys commands."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Iterator

import msgpack
import numpy as np
import numpy.typing as npt
import pytest
import zenoh

from robot.config import RobotConfig
from robot.daemon import RobotDaemon
from robot.hardware import EncoderReading
from swarm.core.acks import AckWaiter
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.camera_feed import Frame
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.kinematics import wheel_speeds
from swarm.core.messages import MSGPACK, Beacon, Command, Log, PoseBeacon, Recall, Symbol, Viz
from swarm.core.runtime import BadInput
from swarm.core.schema import decode, encode
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_json, open_client, swarm_cli, wait_until
from swarm.sim.render import CeilingRenderer

KEYS = Keys()
BEACON_IN_WORLD = Pose2(1.5, 1.5, 0.5236)


class ScriptedCamera:
    def __init__(self) -> None:
        self.frames: list[Frame] = []

    def read(self, timeout: float) -> Frame | None:
        return self.frames.pop(0) if self.frames else None

    def close(self) -> None:
        pass


class RecordingMotors:
    def __init__(self) -> None:
        self.calls: list[tuple[float, float, float]] = []  # (monotonic time, left, right)

    def set_wheel_speeds(self, left: float, right: float) -> None:
        self.calls.append((time.monotonic(), left, right))

    def stop(self) -> None:
        self.set_wheel_speeds(0.0, 0.0)

    def read_encoders(self) -> EncoderReading | None:
        return EncoderReading(time.time_ns(), 0.0, 0.0)

    def request_encoders(self) -> None:
        pass

    def close(self) -> None:
        pass


Rig = tuple[RobotDaemon, ScriptedCamera, RecordingMotors, zenoh.Session]


@pytest.fixture
def rig(spawn: Callable[..., SwarmProcess]) -> Iterator[Rig]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    robot_session, probe = open_client(endpoint), open_client(endpoint)
    camera, motors = ScriptedCamera(), RecordingMotors()
    config = RobotConfig(id="rt", behaviour="idle")
    daemon = RobotDaemon(
        session=robot_session, config=config, camera_info=CameraInfo.reference(), camera=camera, motors=motors,
        keys=KEYS, bad_input=BadInput(logging.getLogger("test.robot")),
    )
    try:
        daemon.start()
        yield daemon, camera, motors, probe
    finally:
        daemon.close()
        probe.close()
        robot_session.close()


def render(robot_in_world: Pose2) -> npt.NDArray[np.uint8]:
    renderer = CeilingRenderer(camera=UpwardCamera(CameraInfo.reference()), ceiling_height=2.70,
                               geometry=BeaconGeometry(), beacon_in_world=BEACON_IN_WORLD, extent=(0, 0, 3, 3), seed=3)
    return renderer.render(robot_in_world)


def test_poses_fuse_fixes_and_are_never_stale(rig: Rig) -> None:
    """A frame with a fix publishes the fused pose; a frame without one publishes the prediction
    (fix false) while the last fix is younger than max_fix_age (1 s), and nothing after that."""
    daemon, camera, _, probe = rig
    with SampleRecorder(probe, KEYS.robot_pose_beacon("rt"), PoseBeacon, keys=KEYS) as recorder:
        here, far = Pose2(1.7, 1.2, 2.0), Pose2(2.9, 2.9, 0.0)  # far: the beacon is out of view
        t1, t2, t3, t4 = 1_000_000_000, 1_800_000_000, 3_000_000_000, 4_500_000_000
        camera.frames += [Frame(render(here), t1, 1), Frame(render(far), t2, 2), Frame(render(here), t3, 3),
                          Frame(render(far), t4, 4)]
        daemon.step()
        daemon.step()
        assert daemon.localizer.last_reason.startswith("no beacon: ")  # the far frame, with why
        daemon.step()
        daemon.step()
        wait_until(lambda: len(recorder) >= 3, 5.0, "three poses")
        assert daemon.counters["frames"] == 4 and daemon.counters["no_beacon"] == 2
        assert daemon.counters["stale_not_published"] == 1  # t4: 1.5 s after the last fix
    poses = recorder.values()
    assert [p.t for p in poses] == [t1, t2, t3] and [p.seq for p in poses] == [1, 2, 3]
    assert [p.fix for p in poses] == [True, False, True]
    assert poses[1].age == pytest.approx(0.8) and poses[0].age == 0.0 and poses[1].q < poses[0].q
    truth = BEACON_IN_WORLD.inverse().compose(here)
    for p in poses:
        assert math.hypot(p.x - truth.x, p.y - truth.y) < 0.005
        assert abs(p.theta - truth.theta) < math.radians(0.2)
        assert p.beacon == "b1" and p.cov is not None
        cov = np.array(p.cov).reshape(3, 3)
        assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)
    assert poses[1].cov[0] > poses[0].cov[0]  # type: ignore[index]  # prediction: less certain


def step_until(daemon: RobotDaemon, predicate: Callable[[], bool], timeout: float, what: str) -> None:
    def stepped() -> bool:
        daemon.step()
        return predicate()

    wait_until(stepped, timeout, what, interval=0.0)


def test_velocity_commands_hold_only_while_fresh(rig: Rig) -> None:
    daemon, _, motors, probe = rig
    pub = probe.declare_publisher(KEYS.robot_cmd("rt"), encoding=zenoh.Encoding(MSGPACK))
    try:
        pub.put(encode(Command(t=time.time_ns(), kind="velocity", v=0.05, w=0.5)))
        want = wheel_speeds(0.05, 0.5, 0.048)
        step_until(daemon, lambda: bool(motors.calls) and motors.calls[-1][1:] == pytest.approx(want), 5.0,
                   "wheel speeds of the velocity command")
        applied = next(t for t, *lr in motors.calls if tuple(lr) == pytest.approx(want))
        step_until(daemon, lambda: motors.calls[-1][1:] == (0.0, 0.0), 3.0, "motors stopped once commands stop")
        stopped = next(t for t, *lr in motors.calls if t > applied and tuple(lr) == (0.0, 0.0))
        assert stopped - applied <= 0.5 + 0.25  # cmd_timeout plus one control period
        assert daemon.mode == "stopped"

        # too fast: clamped to the limits, keeping the turning radius
        pub.put(encode(Command(t=time.time_ns(), kind="velocity", v=0.5, w=0.5)))
        step_until(daemon, lambda: daemon.mode == "manual", 5.0, "manual mode")
        step_until(daemon, lambda: daemon.modes.last_drive.state == "manual", 2.0, "a manual control tick")
        v, w = daemon.modes.last_drive.v, daemon.modes.last_drive.w
        assert v == pytest.approx(0.12) and w == pytest.approx(0.12)

        # malformed commands are counted, not obeyed
        before = daemon.bad.total
        pub.put(msgpack.packb({"t": 1, "kind": "velocity", "v": float("nan"), "w": 0.0}))
        pub.put(b"\x93garbage")
        step_until(daemon, lambda: daemon.bad.total == before + 2, 5.0, "two bad commands counted")

        pub.put(encode(Command(t=time.time_ns(), kind="stop")))
        step_until(daemon, lambda: daemon.mode == "stopped" and motors.calls[-1][1:] == (0.0, 0.0), 5.0, "stop")
        pub.put(encode(Command(t=time.time_ns(), kind="resume")))
        step_until(daemon, lambda: daemon.mode == "auto", 5.0, "resume")
    finally:
        pub.undeclare()


def test_status_and_logs(rig: Rig) -> None:
    daemon, _, _, probe = rig
    logs: list[Log] = []
    sub = probe.declare_subscriber(KEYS.robot_log("rt"), lambda s: logs.append(decode(Log, s.payload.to_bytes(), "k")))
    try:
        status = wait_until(lambda: get_json(probe, f"{KEYS.robot_status('rt')}?format=json"), 5.0, "status")[0]
        assert status["id"] == "rt" and status["role"] == "robot" and status["mode"] == "auto"
        assert status["config"]["drive"]["v_max"] == 0.12 and status["counters"]["bad_input"] == 0
        probe.put(KEYS.robot_cmd("rt"), encode(Command(t=time.time_ns(), kind="stop")),
                  encoding=zenoh.Encoding(MSGPACK))
        step_until(daemon, lambda: any("mode auto -> stopped" in m.text for m in logs), 5.0, "a log line on stop")
    finally:
        sub.undeclare()


def test_reports_its_internal_state_as_viz_layers_and_symbols(rig: Rig) -> None:
    daemon, camera, _, probe = rig
    got: dict[str, object] = {}
    lock = threading.Lock()

    def on_any(s: zenoh.Sample) -> None:
        key = str(s.key_expr)
        kind = KEYS.parse(key).kind
        msg = decode(Viz if kind == "robot_viz" else Symbol, s.payload.to_bytes(), key)
        with lock:
            got[key] = msg

    subs = [probe.declare_subscriber("swarm/robot/rt/viz/*", on_any),
            probe.declare_subscriber("swarm/robot/rt/symbol/*", on_any)]
    try:
        camera.frames.append(Frame(render(Pose2(1.7, 1.2, 2.0)), 1_000_000_000, 1))
        daemon.step()  # a fix: the filter has a pose and a covariance
        daemon.report_state()
        want = {"swarm/robot/rt/viz/uncertainty", "swarm/robot/rt/viz/neighbours", "swarm/robot/rt/viz/path",
                "swarm/robot/rt/symbol/mode", "swarm/robot/rt/symbol/fix-rate"}
        wait_until(lambda: want <= set(got), 5.0, "every state layer and symbol")
        with lock:
            ellipse = got["swarm/robot/rt/viz/uncertainty"]
            assert isinstance(ellipse, Viz) and ellipse.frame == "robot" and ellipse.items[0].wkt.startswith("POLYGON")
            mode = got["swarm/robot/rt/symbol/mode"]
            assert isinstance(mode, Symbol) and mode.kind == "text"
    finally:
        for s in subs:
            s.undeclare()


def test_a_bad_beacon_announcement_is_counted_not_fatal(rig: Rig) -> None:
    """Announcements that pass the schema but not the geometry (base as long as the legs, a ceiling
    below the camera) are refused, and the robot keeps the beacon it had."""
    daemon, _, _, probe = rig
    before = daemon.bad.total
    enc = zenoh.Encoding(MSGPACK)
    for a, b, ceiling in ((0.26, 0.30, 2.7), (0.45, 0.30, 0.05)):
        probe.put(KEYS.beacon("b1"), encode(Beacon(t=time.time_ns(), ceiling=ceiling, a=a, b=b, r=0.04,
                                                  pose=[1.5, 1.5, 0.5])), encoding=enc)
    step_until(daemon, lambda: daemon.bad.total == before + 2, 5.0, "two refused announcements")
    assert daemon.localizer.geometry == BeaconGeometry() and daemon.localizer.ceiling == 2.70


def test_absurd_waypoints_never_reach_the_robot(rig: Rig) -> None:
    daemon, _, _, probe = rig
    before = daemon.bad.total
    probe.put(KEYS.robot_cmd("rt"), msgpack.packb({"t": 1, "kind": "waypoint", "x": 1.7e308, "y": 0.0,
                                                   "frame": "beacon"}), encoding=zenoh.Encoding(MSGPACK))
    step_until(daemon, lambda: daemon.bad.total == before + 1, 5.0, "the waypoint refused")
    assert daemon.mode == "auto"


def test_commands_with_an_id_are_acknowledged_done_or_refused(rig: Rig) -> None:
    """A command that carries an id gets the robot's answer on robot/{id}/ack: done, or refused with
    the reason (a trajectory while not localized); a command without an id gets none."""
    daemon, _, _, probe = rig
    acks = AckWaiter(probe, KEYS, robot="rt")
    pub = probe.declare_publisher(KEYS.robot_cmd("rt"), encoding=zenoh.Encoding(MSGPACK))
    try:
        pub.put(encode(Command(t=time.time_ns(), kind="stop", id="c-1")))
        step_until(daemon, lambda: daemon.counters["commands"] == 1, 5.0, "the stop applied")
        ack = acks.wait("c-1", 5.0)
        assert ack is not None and (ack.kind, ack.result, ack.reason) == ("stop", "done", "")
        pub.put(encode(Command(t=time.time_ns(), kind="trajectory", shape="square", size=0.5, id="c-2")))
        step_until(daemon, lambda: daemon.counters["commands"] == 2, 5.0, "the trajectory tried")
        ack = acks.wait("c-2", 5.0)
        assert ack is not None and ack.result == "refused" and "not localized" in ack.reason
        pub.put(encode(Command(t=time.time_ns(), kind="resume")))
        step_until(daemon, lambda: daemon.counters["commands"] == 3, 5.0, "the resume applied")
        assert acks.wait("", 0.3) is None
    finally:
        pub.undeclare()
        acks.close()


def test_swarm_send_says_when_no_robot_acknowledges(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    result = swarm_cli("send", "r9", "stop", "--connect", endpoint)
    assert result.returncode == 1 and result.stderr.strip().splitlines() == [
        "AckError: robot r9: stop not acknowledged in 1 s (is it running, reachable, and may this "
        "principal command it?)"]


def test_a_robot_cut_off_from_its_router_holds_still_until_it_is_back(spawn: Callable[..., SwarmProcess]) -> None:
    """The robot asks its real zenoh session whether it reaches a router: when the router dies, it
    holds still after drive.cut_off_after (no one could see or stop it then), and drives again when
    a router is back on the same endpoint."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    camera, motors = ScriptedCamera(), RecordingMotors()
    config = RobotConfig(id="rc", behaviour="idle")
    daemon = RobotDaemon(session=session, config=config, camera_info=CameraInfo.reference(), camera=camera,
                         motors=motors, keys=KEYS, bad_input=BadInput(logging.getLogger("test.robot")),
                         router_link=lambda: bool(session.info.routers_zid()))
    try:
        daemon.start()
        step_until(daemon, daemon.linked, 5.0, "the robot linked to its router")
        router.stop()
        step_until(daemon, lambda: not daemon.linked(), 10.0, "the cut noticed (the session's lease)")
        step_until(daemon, lambda: daemon.modes.last_drive.state == "cut off", 2.0 + 3.0, "held still, cut off")
        assert motors.calls[-1][1:] == (0.0, 0.0)
        spawn("router", "--listen", endpoint)
        step_until(daemon, lambda: daemon.linked() and daemon.modes.last_drive.state != "cut off", 15.0,
                   "driving on its own behaviour again once the router is back")
    finally:
        daemon.close()
        session.close()


def test_a_recall_of_its_beacon_and_epoch_is_heard_and_one_of_another_is_not(rig: Rig) -> None:
    daemon, _, _, probe = rig
    put = probe.declare_publisher(KEYS.navigator_recall("n1"), encoding=zenoh.Encoding(MSGPACK))
    try:
        put.put(encode(Recall(t=time.time_ns(), beacon="b2", epoch=0, robots=["rt"])))  # another beacon's
        put.put(encode(Recall(t=time.time_ns(), beacon="b1", epoch=0, robots=["r9"])))  # another robot
        put.put(b"\x01")  # malformed: counted
        step_until(daemon, lambda: daemon.bad.total == 1, 5.0, "the bad recall counted")
        assert daemon.counters["recalls"] == 0
        put.put(encode(Recall(t=time.time_ns(), beacon="b1", epoch=0, robots=["r2", "rt"])))
        step_until(daemon, lambda: daemon.counters["recalls"] == 1, 5.0, "the recall of its own beacon heard")
        assert daemon.modes.recalled_until < daemon.monotonic()  # an idle robot stands where it was put
    finally:
        put.undeclare()
