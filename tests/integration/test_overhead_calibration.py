"""`swarm calibrate camera` on chessboard views rendered through the simulated overhead camera's
lens (swarm.sim.chessboard) recovers its distortion: the observer can calibrate the sim's camera
as it would a real one, and undistort with the result (swarm.core.camera.undistort_pixels)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from swarm.core.camera import load_camera_info, undistort_pixels
from swarm.core.testing import swarm_cli
from swarm.sim.chessboard import chessboard_views
from swarm.sim.overhead_camera import sim_overhead_camera
from swarm.sim.profiles import layer_sim_config


def test_calibrating_the_sim_overhead_camera_recovers_its_lens(tmp_path: Path) -> None:
    camera = sim_overhead_camera(layer_sim_config())
    assert camera.has_distortion
    paths = []
    for i, img in enumerate(chessboard_views(camera, views=12, seed=3)):
        paths.append(str(tmp_path / f"view_{i:02d}.png"))
        cv2.imwrite(paths[-1], img)
    out = tmp_path / "fit.yaml"
    result = swarm_cli("calibrate", "camera", *paths, "--board", "9x6", "--square", "0.04", "--out", str(out),
                       timeout=120)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["rms_px"] < 0.3 and report["views_used"] >= 10
    fit = load_camera_info(out)
    true = camera.camera_info()
    assert np.allclose(fit.K, true.K, rtol=0.01, atol=2.0)
    assert -0.25 < fit.D[0] < -0.15  # the barrel lens, found
    # undistorted points: the fitted camera undistorts like the true one over the image
    us, vs = np.meshgrid(np.linspace(20, camera.width - 20, 15), np.linspace(20, camera.height - 20, 11))
    px = np.c_[us.ravel(), vs.ravel()]
    err = np.hypot(*(undistort_pixels(fit, px) - undistort_pixels(true, px)).T)
    assert err.max() < 1.5 and np.median(err) < 0.5
    # and they are the true undistorted pixels: what H_image_to_world maps to the LED plane
    world = np.array([[0.3, 0.4], [1.5, 1.5], [2.8, 2.7], [0.1, 2.9]])
    shown = camera.world_to_image(world)
    hom = np.c_[undistort_pixels(fit, shown), np.ones(4)] @ camera.H_image_to_world.T
    assert np.hypot(*(hom[:, :2] / hom[:, 2:] - world).T).max() < 0.01
