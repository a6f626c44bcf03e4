"""The observer's fixed overhead camera, simulated: a tilted view of the arena with robots' blinking
LEDs. This module gathers the pieces, one concept each:

- ``swarm.sim.overhead_camera``  the camera: geometry, H_image_to_world (on undistorted pixels), lens
- ``swarm.sim.led_clock``        an LED on its own clock, and what an exposure of it records
- ``swarm.sim.frame_timing``     capture times with jitter, dropped and doubled frames
- ``swarm.sim.overhead_render``  one frame: floor, bodies, LEDs, distractors, occluders, noise, JPEG
- ``swarm.sim.distractors``      lamps, reflections, a moving glare, a foreign blinker, over time
- ``swarm.sim.clip_motion``      how a clip's robots drive, close passes included
- ``swarm.sim.overhead_clip``    ``make_clip``: a simulated video with its ground truth
- ``swarm.sim.realism``          ``OverheadWorld``: which effects are on (REALISTIC, IDEAL)
"""

from __future__ import annotations

from swarm.sim.clip_motion import interpolate, simulate
from swarm.sim.distractors import (
    ClockedBlinker,
    DistractorScene,
    MovingGlare,
    default_distractors,
    distractor_scene,
    random_pattern,
)
from swarm.sim.frame_timing import Capture, FrameFaults
from swarm.sim.led_clock import Colour, LedClock, blink_colour
from swarm.sim.overhead_camera import Arena, OverheadCamera, default_overhead_camera
from swarm.sim.overhead_clip import BlinkCodeLike, Clip, TruthRow, make_clip
from swarm.sim.overhead_render import (
    BLUE_CORE,
    BLUE_HALO,
    BODY_BGR,
    GREEN_CORE,
    GREEN_HALO,
    Distractor,
    Led,
    Occluder,
    OverheadRenderer,
    jpeg_round_trip,
    mix_light,
)
from swarm.sim.realism import IDEAL, REALISTIC, OverheadWorld

__all__ = [
    "BLUE_CORE", "BLUE_HALO", "BODY_BGR", "GREEN_CORE", "GREEN_HALO", "IDEAL", "REALISTIC", "Arena", "BlinkCodeLike",
    "Capture", "Clip", "ClockedBlinker", "Colour", "Distractor", "DistractorScene", "FrameFaults", "Led", "LedClock",
    "MovingGlare", "Occluder", "OverheadCamera", "OverheadRenderer", "OverheadWorld", "TruthRow", "blink_colour",
    "default_distractors", "default_overhead_camera", "distractor_scene", "interpolate", "jpeg_round_trip",
    "make_clip", "mix_light", "random_pattern", "simulate",
]
