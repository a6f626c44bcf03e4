"""``swarm sim``'s configuration (layered by swarm.core.config)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

from swarm.core.errors import ConfigError
from swarm.core.fields import at_least, positive, within
from swarm.core.keys import check_id
from swarm.sim.lighting import lighting
from swarm.sim.projector_optics import ProjectorOptics
from swarm.sim.realism import WEBCAM_DISTORTION, check_world_values


@dataclass(frozen=True)
class SimBeacon:
    """Where the navigator's projector really puts the beacon (the navigator has its own belief)."""

    a: float = 0.45
    b: float = 0.30
    r: float = 0.04
    pose: tuple[float, float, float] = (1.5, 1.5, 0.5236)  # B in G: X_b, Y_b, Phi_b
    # the projector's optics (swarm.sim.projector_optics; all off with profile=ideal): the disks' edges
    # blurred on the ceiling (sigma, m), the share of light lost 0.6 m from its axis, room light on the
    # ceiling (grey levels), and a tilt of its mount (rad, about G's x and y) that the navigator does not
    # know (0 by default: a projector levelled when it was mounted; 1 deg moves every fix by 45 mm)
    defocus: Annotated[float, within(0.0, 0.05, "m")] = 0.003
    vignetting: Annotated[float, within(0.0, 0.9, "share")] = 0.2
    ambient: Annotated[float, within(0.0, 150.0, "grey levels")] = 15.0
    tilt_x: Annotated[float, within(-0.2, 0.2, "rad")] = 0.0
    tilt_y: Annotated[float, within(-0.2, 0.2, "rad")] = 0.0
    projector_height: Annotated[float, within(0.0, 2.0, "m above the floor")] = 0.15

    def optics(self) -> ProjectorOptics:
        return ProjectorOptics(height_m=self.projector_height, tilt_x=self.tilt_x, tilt_y=self.tilt_y,
                               defocus_m=self.defocus, vignetting=self.vignetting, ambient=self.ambient)


@dataclass(frozen=True)
class SimOverhead:
    """The observer's fixed camera over the arena, as the simulator renders it.

    The realism keys (from ``led_rate_error`` on) are swarm.sim.realism.OverheadWorld's; all on by
    default, all off with ``profile=ideal`` (swarm.sim.profiles). Frames go out on
    ``sim/overhead/{id}`` with ``t`` the capture time (the exposure's START, jitter included) and
    ``seq`` the camera's capture index: it jumps after a dropped frame and repeats for a doubled one.
    """

    enabled: bool = True
    id: str = "o1"  # the observer this camera belongs to: frames on sim/overhead/{id}
    width: Annotated[int, at_least(16, "pixels")] = 640
    height: Annotated[int, at_least(16, "pixels")] = 480
    fps: Annotated[float, positive("the LEDs' blink codes count frames of this camera")] = 15.0
    tilt_deg: float = 25.0
    keys_file: str = ""  # the keys file (the LEDs' blink codes); empty: generated (observer.blink_codes)
    distractors: bool = True  # lamps, a reflection and a light blinking an unknown code
    led_rate_error: float = 0.01  # each LED's rate is (1 + eps) x fps, eps ~ U(-e, e)
    led_async: bool = True  # a continuous random phase per LED (false: whole frames)
    exposure_frac: float = 0.5  # exposure time / frame period: a switch inside it mixes the colours
    jitter_ms: float = 2.0  # sigma of the capture-time jitter
    drop_rate: float = 0.01  # probability a frame is lost (not published: seq jumps)
    dup_rate: float = 0.003  # probability a frame is delivered twice
    jpeg_quality: int = 75  # MJPG webcam compression, 1..100 (0: off)
    distortion: tuple[float, float, float, float, float] = WEBCAM_DISTORTION  # lens plumb_bob k1 k2 p1 p2 k3
    glare: bool = True  # a specular reflection drifting across the floor
    lamps: int = 2  # steady lamps in view (with distractors)

    def __post_init__(self) -> None:
        check_id(self.id, "observer id")
        check_world_values(self)
        if self.jitter_ms * 1e-3 >= 0.5 / self.fps:
            raise ConfigError(f"overhead.jitter_ms must be under half a frame ({500 / self.fps:.1f} ms), "
                              f"got {self.jitter_ms}")


@dataclass(frozen=True)
class SimScene:
    """What is on the ceiling besides the tiles and the beacon (swarm.sim.ceilings)."""

    fixtures: bool = False  # lamps, grilles, panels, detectors... at the default sites
    lighting: str = "C1"  # the paper's C1..C5, C6..C8; switch live: swarm get 'swarm/sim/lighting?set=C3'
    # effects on the lighting, realistic by default; each has an 'off' value (with fixtures only)
    lamp_level: Annotated[float, within(0.0, 2.0, "every tube's output (aged tubes); off: 1.0")] = 0.9
    failing_lamp: Annotated[int, at_least(-1, "index of a failing tube among the scene's lamps; off: -1")] = 6
    flicker: Annotated[float, within(0.0, 1.0, "share of frames the failing tube is lit; 0: dark for good")] = 0.3
    day_swing: Annotated[float, within(0.0, 1.0, "daylight moves by +-this share through a day; off: 0.0")] = 0.4
    day_period: Annotated[float, positive("s: one simulated day")] = 600.0
    auto_exposure: bool = True  # the robots' cameras adapt their exposure (swarm.sim.render); off: false

    def __post_init__(self) -> None:
        lighting(self.lighting)  # ConfigError naming the allowed ones


Profile = Literal["realistic", "ideal"]


@dataclass(frozen=True)
class SimConfig:
    id: str = "sim"
    profile: Profile = "realistic"  # ideal: every realism effect off (swarm.sim.profiles), for debugging
    robots: tuple[str, ...] = ("r1", "r2", "r3", "r4")
    arena: tuple[float, float, float, float] = (0.0, 0.0, 3.0, 3.0)  # x_min, y_min, x_max, y_max in G
    start_radius: float = 0.5  # robots start within this distance (m) of the beacon origin
    # the first robots' start poses in G (X, Y, Theta), one each, in the order of ``robots``; the
    # others start at random within start_radius
    robot_starts: tuple[tuple[float, float, float], ...] = ()
    seed: int = 0
    physics_hz: Annotated[float, positive("integration, truth and encoder rate (Hz)")] = 50.0
    camera_hz: Annotated[float, positive("frames per second per robot")] = 10.0
    camera_file: str = ""  # camera_info YAML of the robots' cameras (default: the packaged reference)
    h_cam: float | None = None
    ceiling: Annotated[float, positive("H, metres")] = 2.70
    wheel_base: Annotated[float, positive("m")] = 0.048
    motor_timeout: Annotated[float, positive("s: the simulated motor controller stops when commands stop")] = 0.5
    noise_sigma: float = 2.0  # camera sensor noise, grey levels
    motor_ports: tuple[int, ...] = ()  # one per robot: its motor controller on socket://127.0.0.1:PORT
    #   (the serial protocol of docs/motor-protocol.md); empty: wheels on sim/wheels/{id} over zenoh
    # s: motion blur over the exposure (0: none; each frame then costs subframes renders)
    exposure: Annotated[float, at_least(0.0, "s of motion blur (0: none)")] = 0.0
    subframes: Annotated[int, at_least(1, "sub-poses averaged over an exposure")] = 8
    beacon: SimBeacon = field(default_factory=SimBeacon)
    # mobile navigators (navigator motion.kind=sim): bodies driven on sim/wheels/{id}, their truth on
    # sim/truth/{id}; each one's beacon is lit above its body while its projector (sim/projector/{id})
    # is on; the first starts at beacon.pose, the others at navigator_starts (one pose each: X, Y, Phi)
    navigators: tuple[str, ...] = ()
    navigator_starts: tuple[tuple[float, float, float], ...] = ()
    navigator_wheel_base: Annotated[float, positive("m")] = 0.10
    # each of a navigator's wheels' radius is off by up to this share (seeded): its odometry drifts as a
    # real body's does (0: exact encoders, the ideal profile)
    navigator_wheel_error: Annotated[float, within(0.0, 0.2, "share of a wheel's travel")] = 0.005
    overhead: SimOverhead = field(default_factory=SimOverhead)
    scene: SimScene = field(default_factory=SimScene)

    def __post_init__(self) -> None:
        if self.motor_ports and len(self.motor_ports) != len(self.robots):
            raise ConfigError(f"motor_ports: one port per robot ({len(self.robots)}), got {list(self.motor_ports)}")
        if len(set(self.robots)) != len(self.robots):
            raise ConfigError(f"robots: duplicate ids in {list(self.robots)}")
        for rid in self.robots:
            check_id(rid, "robot id")
        for nid in self.navigators:
            check_id(nid, "navigator id")
        if set(self.navigators) & set(self.robots) or len(set(self.navigators)) != len(self.navigators):
            raise ConfigError(f"navigators: ids must be distinct and not robots', got {list(self.navigators)}")
        if len(self.robot_starts) > len(self.robots):
            raise ConfigError(f"robot_starts: at most one start pose per robot ({len(self.robots)}), "
                              f"got {len(self.robot_starts)}")
        if len(self.navigator_starts) < len(self.navigators) - 1:
            raise ConfigError(f"navigator_starts: one start pose for each navigator after the first "
                              f"({len(self.navigators) - 1}), got {len(self.navigator_starts)}")
