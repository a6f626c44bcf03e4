"""The sim's realism config keys (overhead.*), the realistic and ideal profiles, and the live
overhead feed that follows them (swarm.sim.profiles, swarm.sim.overhead_feed.OverheadFeed)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from swarm.core.errors import ConfigError
from swarm.sim.config import SimConfig
from swarm.sim.overhead_feed import OverheadFeed
from swarm.sim.profiles import EFFECTS_OFF, apply_profile, layer_sim_config, profile_values
from swarm.sim.realism import IDEAL, OVERHEAD_OFF, REALISTIC, world_from


def test_realistic_is_the_default_and_every_effect_has_a_key() -> None:
    cfg = layer_sim_config()
    assert cfg.profile == "realistic"
    assert world_from(cfg.overhead) == REALISTIC
    o = cfg.overhead
    assert o.drop_rate == 0.01 and o.jpeg_quality == 75 and o.distortion[0] == pytest.approx(-0.2)
    assert set(EFFECTS_OFF["overhead"]) <= {f.name for f in dataclasses.fields(o)}
    assert profile_values("realistic") == {}


def test_the_ideal_profile_switches_every_effect_off_and_overrides_still_win() -> None:
    cfg = layer_sim_config(flags={"profile": "ideal"})
    assert cfg.profile == "ideal"
    for key, off in EFFECTS_OFF["overhead"].items():
        assert getattr(cfg.overhead, key) == off, key
    assert world_from(cfg.overhead, IDEAL) == IDEAL
    assert world_from(cfg.overhead) == dataclasses.replace(IDEAL, close_passes=REALISTIC.close_passes)
    for key, off in EFFECTS_OFF["scene"].items():  # the ceiling's lighting effects and auto-exposure too
        assert getattr(cfg.scene, key) == off and getattr(layer_sim_config().scene, key) != off, key
    mixed = layer_sim_config(overrides=["profile=ideal", "overhead.jpeg_quality=70"])
    assert mixed.overhead.jpeg_quality == 70 and mixed.overhead.drop_rate == 0.0
    assert apply_profile(SimConfig(), "ideal").overhead.distortion == OVERHEAD_OFF["distortion"]


def test_config_keys_are_layered_and_bad_values_rejected_in_one_line() -> None:
    cfg = layer_sim_config(overrides=["overhead.drop_rate=0.02", "overhead.distortion=[-0.3,0.08,0,0,0]"])
    assert cfg.overhead.drop_rate == 0.02 and cfg.overhead.distortion == (-0.3, 0.08, 0.0, 0.0, 0.0)
    assert cfg.overhead.jitter_ms == 2.0  # untouched
    for bad, words in [("overhead.drop_rate=0.7", "drop_rate"), ("overhead.jpeg_quality=400", "jpeg_quality"),
                       ("overhead.exposure_frac=0", "exposure_frac"), ("overhead.distortion=[1,2]", "distortion"),
                       ("overhead.jitter_ms=-1", "jitter_ms"), ("profile=fancy", "profile"),
                       ("overhead.lamps=0", "lamps")]:
        with pytest.raises(ConfigError, match=words) as err:
            layer_sim_config(overrides=[bad])
        assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="profile"):
        profile_values("fancy")


def _feed(profile: str, **overhead: object) -> OverheadFeed:
    cfg = layer_sim_config(flags={"profile": profile}, overrides=[f"overhead.{k}={v}" for k, v in overhead.items()])
    return OverheadFeed(dataclasses.replace(cfg, robots=("r1", "r2", "r3")), seed=3, start=100.0)


def test_the_live_feed_drops_doubles_and_stamps_capture_times() -> None:
    feed = _feed("realistic", drop_rate=0.1, dup_rate=0.05)
    positions = {"r1": (1.0, 1.0), "r2": (2.0, 1.5), "r3": (1.5, 2.5)}
    seqs: list[int] = []
    for k in range(300):
        due = feed.due
        assert abs(due - (100.0 + k / feed.fps)) <= 0.006 + 1e-9  # jitter of a few ms, bounded
        seq, t, images = feed.capture(positions)
        assert seq == k and t == due
        seqs += [seq] * len(images)
        if len(images) == 2:
            assert images[0] is images[1]
    assert 10 < feed.dropped < 50 and 3 < feed.doubled < 30
    assert len(set(seqs)) == 300 - feed.dropped and len(seqs) == 300 - feed.dropped + feed.doubled
    assert feed.camera.has_distortion and feed.renderer.jpeg_quality == 75
    assert any(abs(c.eps) > 1e-4 for c in feed.clocks.values()) and feed.scene.glares


def test_the_ideal_feed_is_frame_locked_and_loses_nothing() -> None:
    feed = _feed("ideal")
    positions = {"r1": (1.0, 1.0), "r2": (2.0, 1.5), "r3": (1.5, 2.5)}
    for k in range(100):
        assert feed.due == pytest.approx(100.0 + k / feed.fps, abs=1e-9)
        seq, _, images = feed.capture(positions)
        assert seq == k and len(images) == 1
    assert feed.dropped == feed.doubled == 0
    assert not feed.camera.has_distortion and feed.renderer.jpeg_quality is None
    assert not feed.scene.glares and not feed.scene.blinkers
    for c in feed.clocks.values():
        assert c.rate == 1.0 and c.phase == int(c.phase)
        assert all(c.blue_share(k, k + 0.5) in (0.0, 1.0) for k in range(40))
    a = feed.render(positions, 7.0)
    assert a.shape == (480, 640, 3) and np.median(a) > 10


@pytest.mark.parametrize("profile", ["realistic", "ideal"])
def test_swarm_up_passes_the_profile_and_writes_the_overhead_camera_file(tmp_path: Path, profile: str) -> None:
    import argparse

    from observer.homography import load_homography
    from swarm.cli.up import add_arguments, specs
    from swarm.core.camera import load_camera_info

    p = argparse.ArgumentParser()
    add_arguments(p)
    args = p.parse_args(["--robots", "2", "--profile", profile, "--motors", "zenoh"])
    out = specs(args, tmp_path)
    sim = next(s for s in out if s.name == "sim")
    assert sim.argv[sim.argv.index("--profile") + 1] == profile
    info = load_camera_info(tmp_path / "overhead_camera.yaml")
    H = load_homography(tmp_path / "homography.yaml")
    cfg = layer_sim_config(flags={"profile": profile})
    feed = OverheadFeed(dataclasses.replace(cfg, robots=("r1", "r2")), seed=0)
    assert info.has_distortion == (profile == "realistic")
    assert np.allclose(info.D, feed.camera.D)
    assert np.allclose(info.K, feed.camera.K) and np.allclose(H, feed.camera.H_image_to_world)


def test_the_ideal_profile_gives_a_navigator_exact_wheels() -> None:
    assert layer_sim_config().navigator_wheel_error > 0
    assert layer_sim_config(flags={"profile": "ideal"}).navigator_wheel_error == 0.0
