"""``swarm sim``'s configuration (layered by swarm.core.config)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from swarm.core.errors import ConfigError
from swarm.core.keys import check_id
from swarm.sim.lighting import lighting
from swarm.sim.realism import WEBCAM_DISTORTION, check_world_values


@dataclass(frozen=True)
class SimBeacon:
    """Where the navigator's projector really puts the beacon (the navigator has its own belief)."""

    a: float = 0.45
    b: float = 0.30
    r: float = 0.04
    pose: tuple[float, float, float] = (1.5, 1.5, 0.5236)  # B in G: X_b, Y_b, Phi_b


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
    width: int = 640
    height: int = 480
    fps: float = 15.0  # the LEDs' blink codes count frames of this camera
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
        if self.width < 16 or self.height < 16 or self.fps <= 0:
            raise ConfigError(f"overhead: width, height must be >= 16 and fps > 0, got {self.width}x{self.height}"
                              f" at {self.fps}")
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
    lamp_level: float = 0.9  # every tube's output (aged tubes); off: 1.0
    failing_lamp: int = 6  # index of a failing tube among the scene's lamps (6: one of s7's); off: -1
    flicker: float = 0.3  # share of frames the failing tube is lit; 0: dark for good
    day_swing: float = 0.4  # daylight moves by +-this share through a day; off: 0.0
    day_period: float = 600.0  # s: one simulated day
    auto_exposure: bool = True  # the robots' cameras adapt their exposure (swarm.sim.render); off: false

    def __post_init__(self) -> None:
        lighting(self.lighting)  # ConfigError naming the allowed ones
        if not (0.0 <= self.lamp_level <= 2.0 and 0.0 <= self.flicker <= 1.0 and 0.0 <= self.day_swing <= 1.0
                and self.day_period > 0 and self.failing_lamp >= -1):
            raise ConfigError(f"scene: lamp_level in [0, 2], flicker in [0, 1], day_swing in [0, 1], day_period > 0 "
                              f"and failing_lamp >= -1, got {self.lamp_level}, {self.flicker}, {self.day_swing}, "
                              f"{self.day_period}, {self.failing_lamp}")


Profile = Literal["realistic", "ideal"]


@dataclass(frozen=True)
class SimConfig:
    id: str = "sim"
    profile: Profile = "realistic"  # ideal: every realism effect off (swarm.sim.profiles), for debugging
    robots: tuple[str, ...] = ("r1", "r2", "r3", "r4")
    arena: tuple[float, float, float, float] = (0.0, 0.0, 3.0, 3.0)  # x_min, y_min, x_max, y_max in G
    start_radius: float = 0.5  # robots start within this distance (m) of the beacon origin
    seed: int = 0
    physics_hz: float = 50.0  # integration, truth and encoder rate
    camera_hz: float = 10.0  # frames per second per robot
    camera_file: str = ""  # camera_info YAML of the robots' cameras (default: the packaged reference)
    h_cam: float | None = None
    ceiling: float = 2.70  # H, metres
    wheel_base: float = 0.048
    motor_timeout: float = 0.5  # s: the simulated motor controller stops when commands stop
    noise_sigma: float = 2.0  # camera sensor noise, grey levels
    motor_ports: tuple[int, ...] = ()  # one per robot: its motor controller on socket://127.0.0.1:PORT
    #   (the serial protocol of docs/motor-protocol.md); empty: wheels on sim/wheels/{id} over zenoh
    exposure: float = 0.0  # s: motion blur over the exposure (0: none; each frame then costs subframes renders)
    subframes: int = 8  # sub-poses averaged over an exposure
    beacon: SimBeacon = field(default_factory=SimBeacon)
    overhead: SimOverhead = field(default_factory=SimOverhead)
    scene: SimScene = field(default_factory=SimScene)

    def __post_init__(self) -> None:
        if self.exposure < 0 or self.subframes < 1:
            raise ConfigError(f"exposure must be >= 0 and subframes >= 1, got {self.exposure}, {self.subframes}")
        for name in ("physics_hz", "camera_hz", "ceiling", "wheel_base", "motor_timeout"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if self.motor_ports and len(self.motor_ports) != len(self.robots):
            raise ConfigError(f"motor_ports: one port per robot ({len(self.robots)}), got {list(self.motor_ports)}")
        if len(set(self.robots)) != len(self.robots):
            raise ConfigError(f"robots: duplicate ids in {list(self.robots)}")
        for rid in self.robots:
            check_id(rid, "robot id")
