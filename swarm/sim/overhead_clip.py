"""Simulated overhead clips: robots driving in the arena, their LEDs blinking their codes on their
own clocks, seen by the overhead camera of a realistic (or ideal) world, with ground truth per
video frame (pure; frames rendered on demand).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from observer.blink_codes import generate_blink_codes
from swarm.core.errors import ConfigError
from swarm.sim.clip_motion import interpolate, simulate
from swarm.sim.distractors import DistractorScene, distractor_scene
from swarm.sim.frame_timing import Capture, FrameFaults
from swarm.sim.led_clock import Colour, LedClock
from swarm.sim.overhead_camera import Arena, OverheadCamera, default_overhead_camera
from swarm.sim.overhead_render import Distractor, Led, Occluder, OverheadRenderer
from swarm.sim.realism import REALISTIC, OverheadWorld

if TYPE_CHECKING:
    from pathlib import Path

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]


class BlinkCodeLike(Protocol):
    @property
    def id(self) -> str: ...
    @property
    def blue(self) -> int: ...
    @property
    def green(self) -> int: ...


@dataclass(frozen=True)
class TruthRow:
    """One robot in one video frame: its LED in the image (u, v) and in G (x, y), heading, and whether
    the LED can be seen. ``odom_theta`` is its heading in its own odometry frame, ``w`` its turn rate,
    ``speed`` its forward speed (m/s). ``colour`` is the LED's colour for most of the exposure,
    ``blue_share`` the share of the exposure it was blue; ``t`` the frame's capture time (its
    exposure start, s from the clip's start, jitter included) and ``k`` the camera's capture index
    (k > video frame index after dropped frames)."""

    id: str
    u: float
    v: float
    x: float
    y: float
    theta: float
    visible: bool
    colour: Colour
    odom_theta: float
    w: float
    speed: float
    t: float = 0.0
    blue_share: float = 1.0
    k: int = 0


@dataclass
class Clip:
    """A simulated overhead video: frames rendered on demand, ground truth per VIDEO frame.

    ``captures[i]`` says when video frame i was captured (a dropped capture is simply missing, a
    doubled one appears twice: ``duplicate``); ``clocks`` are the LEDs' clocks
    (swarm.sim.led_clock), ``phases`` their phases phi; ``exposure_s`` the exposure time.
    ``distractors`` are the steady ones, ``scene`` adds those that blink on their own clock or move
    (``distractors_at(i)``: all of them in frame i).
    """

    camera: OverheadCamera
    renderer: OverheadRenderer
    codes: list[BlinkCodeLike]
    fps: float
    truth: list[list[TruthRow]]
    phases: dict[str, float]
    distractors: list[Distractor] = field(default_factory=list)
    occluders: list[Occluder] = field(default_factory=list)
    clocks: dict[str, LedClock] = field(default_factory=dict)
    captures: list[Capture] = field(default_factory=list)
    world: OverheadWorld = REALISTIC
    exposure_s: float = 0.0
    scene: DistractorScene = field(default_factory=DistractorScene)

    def __len__(self) -> int:
        return len(self.truth)

    @property
    def dropped(self) -> int:
        """Captures the camera lost within the clip."""
        return (self.captures[-1].k + 1 - len({c.k for c in self.captures})) if self.captures else 0

    @property
    def duplicates(self) -> int:
        """Video frames that repeat the previous one."""
        return sum(c.duplicate for c in self.captures)

    @property
    def distractor_px(self) -> FloatArray:
        """Image positions (D, 2) of the distractors that stay put (steady ones and clocked blinkers)."""
        fixed = [(d.x, d.y) for d in self.distractors] + [(b.x, b.y) for b in self.scene.blinkers]
        if not fixed:
            return np.zeros((0, 2))
        return self.camera.world_to_image(np.array(fixed))

    def distractors_at(self, i: int) -> list[Distractor]:
        """Every distractor as video frame ``i`` shows it (moving glares where they are then)."""
        cap = self.captures[i] if self.captures else Capture(i, i / self.fps, float(i))
        return [*self.distractors, *self.scene.at(cap.t, cap.tau, self.exposure_s * self.fps)]

    def distractor_px_at(self, i: int) -> FloatArray:
        """Image positions (D, 2) of every distractor in video frame ``i``."""
        ds = self.distractors_at(i)
        return self.camera.world_to_image(np.array([[d.x, d.y] for d in ds])) if ds else np.zeros((0, 2))

    def frame(self, i: int) -> U8Image:
        if self.captures and self.captures[i].duplicate and i > 0:
            return self.frame(i - 1)  # the same image, delivered again
        leds = [Led(r.x, r.y, r.colour if not any(o.hides(r.x, r.y, i) for o in self.occluders) else None,
                    blue_share=r.blue_share)
                for r in self.truth[i]]
        return self.renderer.render(leds, distractors=self.distractors_at(i), occluders=self.occluders, frame=i)

    def frames(self) -> Iterator[U8Image]:
        for i in range(len(self.truth)):
            yield self.frame(i)

    def write(self, path: str | Path, fourcc: str = "mp4v") -> None:
        """Write the clip as a video file (``mp4v`` for .mp4, ``MJPG`` for .avi)."""
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), self.fps,
                                 (self.camera.width, self.camera.height))
        if not writer.isOpened():
            raise ConfigError(f"{path}: OpenCV cannot write {fourcc} video here")
        try:
            for img in self.frames():
                writer.write(img)
        finally:
            writer.release()


def make_clip(n_robots: int = 8, frames: int = 300, *, seed: int = 0, fps: float = 30.0,
              camera: OverheadCamera | None = None, codes: Sequence[BlinkCodeLike] | None = None,
              distractors: bool | Sequence[Distractor] = True, occluder: bool | Occluder | None = True,
              arena: Arena = (0.0, 0.0, 3.0, 3.0), speed: float = 0.15, noise_sigma: float = 2.0,
              led_radius_px: float | None = None, world: OverheadWorld = REALISTIC) -> Clip:
    """Simulate ``n_robots`` wandering the arena for ``frames`` video frames, each LED blinking its
    blink code on its own clock; with ``distractors`` (True: a lamp, a reflection and a blinker just
    outside the arena) and an ``occluder`` (True: a 0.7 m board over a random robot and its
    surroundings for the middle third of the clip). ``codes`` default to
    ``observer.blink_codes.generate_blink_codes``.

    ``world`` (swarm.sim.realism): REALISTIC (default) or IDEAL, or any mix: LED clocks off the
    camera's rate with a random phase, an exposure of ``exposure_frac`` of a frame (switch frames
    mix blue and green), jittered capture times, dropped frames (missing from the video: the truth
    is per video frame, with each frame's capture time ``t``) and doubled frames, JPEG
    compression, the lens' distortion (of the default camera; a given ``camera`` is used as it
    is), a moving glare, more lamps, the foreign blinker on its own clock (with
    ``distractors=True``) and close passes between robots.
    """
    rng = np.random.default_rng(seed)
    cam = camera or default_overhead_camera(arena, distortion=world.distortion)
    if codes is None:
        codes = generate_blink_codes(n_robots)
    if len(codes) < n_robots:
        raise ConfigError(f"make_clip: {n_robots} robots but only {len(codes)} blink codes")
    codes = list(codes[:n_robots])
    renderer = OverheadRenderer(cam, seed=seed, noise_sigma=noise_sigma, led_radius_px=led_radius_px, arena=arena,
                                jpeg_quality=world.jpeg_quality)
    body = renderer.body_radius_m
    timing = FrameFaults(fps, world.jitter_ms / 1e3, world.drop_rate, world.dup_rate)
    captures = timing.schedule(frames, np.random.default_rng([seed, 23]))
    steps = (captures[-1].k + 1 if captures else 0) + (1 if world.jitter_ms > 0 else 0)
    poses, speeds, rates = simulate(n_robots, steps, fps, arena, rng, speed, body, close_passes=world.close_passes,
                                    pass_rng=np.random.default_rng([seed, 29]))
    clocks = {k.id: LedClock.random(k.blue, k.green, rng, world.led_rate_error, whole_phase=not world.led_async)
              for k in codes}
    odom_offset = rng.uniform(-math.pi, math.pi, n_robots)
    scene = DistractorScene()
    if distractors is True:
        scene = distractor_scene(arena, rng, led_async=world.led_async, led_rate_error=world.led_rate_error,
                                 glare=world.glare, lamps=world.lamps)
        dist_list, scene.static = scene.static, []
    elif distractors is False:
        dist_list = []
    else:
        dist_list = list(distractors)
    occ_list: list[Occluder] = []
    if isinstance(occluder, Occluder):
        occ_list = [occluder]
    elif occluder is True:
        x0, y0, x1, y1 = arena
        size = 0.7
        start = frames // 3
        under = poses[captures[start].k if captures else 0, int(rng.integers(n_robots)), :2]  # over a robot
        ox = float(np.clip(under[0] - size * rng.uniform(0.3, 0.7), x0, x1 - size))
        oy = float(np.clip(under[1] - size * rng.uniform(0.3, 0.7), y0, y1 - size))
        occ_list = [Occluder(ox, oy, ox + size, oy + size, start, 2 * frames // 3)]
    truth: list[list[TruthRow]] = []
    margin = renderer.led_radius_px
    for f, cap in enumerate(captures):
        if cap.duplicate and truth:
            truth.append(list(truth[-1]))
            continue
        tau = cap.tau  # the exposure's start in nominal frames: the LED clocks' time base
        here, step = interpolate(poses, tau)
        uv = cam.world_to_image(here[:, :2])
        rows = []
        for i, k in enumerate(codes):
            x, y, th = (float(a) for a in here[i])
            u, v = float(uv[i, 0]), float(uv[i, 1])
            in_image = margin <= u < cam.width - margin and margin <= v < cam.height - margin
            hidden = any(o.hides(x, y, f) for o in occ_list)
            beta = clocks[k.id].blue_share(tau, tau + world.exposure_frac)
            rows.append(TruthRow(id=k.id, u=u, v=v, x=x, y=y, theta=th, visible=in_image and not hidden,
                                 colour="blue" if beta >= 0.5 else "green",
                                 odom_theta=float(np.angle(np.exp(1j * (th + odom_offset[i])))),
                                 w=float(rates[step, i]), speed=float(speeds[step, i]),
                                 t=cap.t, blue_share=beta, k=cap.k))
        truth.append(rows)
    return Clip(camera=cam, renderer=renderer, codes=list(codes), fps=fps, truth=truth,
                phases={i: c.phase for i, c in clocks.items()}, distractors=dist_list, occluders=occ_list,
                clocks=clocks, captures=captures, world=world, exposure_s=world.exposure_frac / fps, scene=scene)
