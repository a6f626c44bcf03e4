"""The overhead camera's frames in the simulated world: each robot's LED blinking its code on its
own clock, captures on the camera's own clock with jitter, drops and doubles (``overhead.*`` keys)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from observer.blink_codes import generate_blink_codes, load_blink_codes
from swarm.core.errors import ConfigError
from swarm.sim.config import SimConfig
from swarm.sim.distractors import DistractorScene, distractor_scene
from swarm.sim.frame_timing import FrameFaults
from swarm.sim.led_clock import LedClock
from swarm.sim.overhead import Led, OverheadRenderer
from swarm.sim.overhead_camera import sim_overhead_camera
from swarm.sim.realism import world_from


class OverheadFeed:
    """The overhead camera's frames, in the world of ``config.overhead``'s realism keys
    (swarm.sim.realism): each robot's LED blinks its code on its own clock; capture k's exposure
    starts at ``start + k / fps + jitter``; a dropped capture is never published, a doubled one is
    published twice (same image, ``seq`` and ``t``). Pure but for its counters: the daemon gives
    it the positions at each capture."""

    def __init__(self, config: SimConfig, *, seed: int, start: float = 0.0) -> None:
        o = config.overhead
        if o.keys_file:
            by_id = {k.id: k for k in load_blink_codes(o.keys_file)}
            missing = [rid for rid in config.robots if rid not in by_id]
            if missing:
                raise ConfigError(f"{o.keys_file}: no blink code for robot(s) {', '.join(missing)}")
            self.codes = {rid: (by_id[rid].blue, by_id[rid].green) for rid in config.robots}
        else:
            generated = generate_blink_codes(len(config.robots)) if config.robots else []
            self.codes = {rid: (k.blue, k.green) for rid, k in zip(config.robots, generated)}
        self.world = w = world_from(o)
        self.fps = o.fps
        rng = np.random.default_rng([seed, 11])
        self.clocks = {rid: LedClock.random(b, g, rng, w.led_rate_error, whole_phase=not w.led_async)
                       for rid, (b, g) in self.codes.items()}
        self.camera = sim_overhead_camera(config)
        self.renderer = OverheadRenderer(self.camera, seed=seed, arena=config.arena, jpeg_quality=w.jpeg_quality)
        self.scene = (distractor_scene(config.arena, rng, led_async=w.led_async, led_rate_error=w.led_rate_error,
                                       glare=w.glare, lamps=w.lamps) if o.distractors else DistractorScene())
        self.faults = FrameFaults(o.fps, w.jitter_ms / 1e3, w.drop_rate, w.dup_rate)
        self._captures = self.faults.captures(np.random.default_rng([seed, 23]))
        self._next = next(self._captures)
        self.start = start
        self.frame = 0  # images rendered
        self.dropped = 0
        self.doubled = 0

    @property
    def due(self) -> float:
        """When (the daemon's clock, s) the next capture's exposure starts."""
        return self.start + self._next[0].t

    def render(self, positions: dict[str, tuple[float, float]], tau: float | None = None) -> npt.NDArray[np.uint8]:
        """The frame whose exposure starts at ``tau`` (nominal frames from the start; default: the
        next rendered frame's number) with the robots at ``positions``."""
        tau = float(self.frame) if tau is None else tau
        span = self.world.exposure_frac
        leds = []
        for rid, (x, y) in positions.items():
            if rid in self.clocks:
                beta = self.clocks[rid].blue_share(tau, tau + span)
                leds.append(Led(x, y, "blue" if beta >= 0.5 else "green", blue_share=beta))
        image = self.renderer.render(leds, distractors=self.scene.at(tau / self.fps, tau, span), frame=self.frame)
        self.frame += 1
        return image

    def skip(self) -> None:
        """Lose the due capture (the renderer fell more than a frame behind)."""
        self._next = next(self._captures)
        self.dropped += 1

    def capture(self, positions: dict[str, tuple[float, float]]) -> tuple[int, float, list[npt.NDArray[np.uint8]]]:
        """The due capture: (seq, its exposure start on the daemon's clock, the images to publish:
        none if dropped, the same twice if doubled); the next one becomes due."""
        cap, dropped, doubled = self._next
        self._next = next(self._captures)
        if dropped:
            self.dropped += 1
            return cap.k, self.start + cap.t, []
        image = self.render(positions, cap.tau)
        self.doubled += doubled
        return cap.k, self.start + cap.t, [image, image] if doubled else [image]
