"""`swarm locate` as README.md's "Offline: locate the beacon in images" says: JSON lines in input
order, ms per image, exit codes, clear errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera, default_camera_file
from swarm.core.geometry import Pose2
from swarm.core.testing import swarm_cli
from swarm.sim.render import CeilingRenderer

BEACON_IN_WORLD = Pose2(1.5, 1.5, 0.5236)
CAMERA = str(default_camera_file())


@pytest.fixture(scope="module")
def frames(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[tuple[str, Pose2 | None]]]:
    folder = tmp_path_factory.mktemp("frames")
    renderer = CeilingRenderer(camera=UpwardCamera(CameraInfo.reference()), ceiling_height=2.70,
                               geometry=BeaconGeometry(), beacon_in_world=BEACON_IN_WORLD, extent=(0, 0, 3, 3), seed=11)
    rng = np.random.default_rng(11)
    out: list[tuple[str, Pose2 | None]] = []
    for i in range(6):
        pose = Pose2(1.5 + rng.uniform(-0.5, 0.5), 1.5 + rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi))
        name = str(folder / f"f{i:03d}.png")
        cv2.imwrite(name, renderer.render(pose))
        out.append((name, BEACON_IN_WORLD.inverse().compose(pose)))
    far = str(folder / "far.png")
    cv2.imwrite(far, renderer.render(Pose2(2.9, 0.1, 0.0)))
    out.insert(3, (far, None))
    return folder, out


def lines(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines()]


def test_poses_in_input_order_with_ms(frames: tuple[Path, list[tuple[str, Pose2 | None]]]) -> None:
    _, cases = frames
    result = swarm_cli("locate", *[n for n, _ in cases], "--camera", CAMERA, "--ceiling", "2.70")
    assert result.returncode == 0, result.stderr
    got = lines(result.stdout)
    assert [g["image"] for g in got] == [n for n, _ in cases]
    for g, (_, truth) in zip(got, cases):
        assert g["ms"] > 0
        if truth is None:
            assert g["ok"] is False and g["reason"].startswith("no beacon")
            continue
        assert g["ok"] is True, g
        assert math.hypot(g["x"] - truth.x, g["y"] - truth.y) < 0.005
        assert abs(g["theta"] - truth.theta) < math.radians(0.3)
        assert set(g["points"]) == {"N", "J", "Q"}


def test_paper_method_and_binned_images(frames: tuple[Path, list[tuple[str, Pose2 | None]]], tmp_path: Path) -> None:
    _, cases = frames
    name, truth = cases[0]
    assert truth is not None
    small = str(tmp_path / "small.png")
    cv2.imwrite(small, cv2.resize(cv2.imread(name, cv2.IMREAD_GRAYSCALE), (320, 240), interpolation=cv2.INTER_AREA))
    for args in (["--method", "paper", name], [small]):
        result = swarm_cli("locate", *args, "--camera", CAMERA, "--ceiling", "2.7")
        assert result.returncode == 0, result.stderr
        [g] = lines(result.stdout)
        assert g["ok"] is True and math.hypot(g["x"] - truth.x, g["y"] - truth.y) < 0.03


def test_unreadable_image_is_reported_and_exit_1(frames: tuple[Path, list[tuple[str, Pose2 | None]]],
                                                 tmp_path: Path) -> None:
    _, cases = frames
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    result = swarm_cli("locate", cases[0][0], str(junk), "--camera", CAMERA, "--ceiling", "2.7")
    assert result.returncode == 1
    got = lines(result.stdout)
    assert got[0]["ok"] is True and got[1] == {"image": str(junk), "ok": False, "reason": "unreadable image"}
    assert f"cannot read image {junk}" in result.stderr


@pytest.mark.parametrize(("extra", "needle"), [
    (["--camera", "/nonexistent.yaml"], "CameraFileError"),
    (["--camera", CAMERA, "--beacon", "0.45,0.30"], "A,B,R"),
    (["--camera", CAMERA, "--ceiling", "-1"], "--ceiling must be"),
])
def test_bad_arguments_are_one_line(frames: tuple[Path, list[tuple[str, Pose2 | None]]], extra: list[str],
                                    needle: str) -> None:
    _, cases = frames
    args = ["locate", cases[0][0], *extra]
    if "--ceiling" not in extra:
        args += ["--ceiling", "2.7"]
    result = swarm_cli(*args)
    assert result.returncode == 1 and result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1 and needle in result.stderr


def test_other_aspect_ratio_is_refused_per_image(frames: tuple[Path, list[tuple[str, Pose2 | None]]],
                                                 tmp_path: Path) -> None:
    _, cases = frames
    odd = tmp_path / "odd.png"
    cv2.imwrite(str(odd), np.full((400, 400), 60, np.uint8))
    result = swarm_cli("locate", str(odd), cases[0][0], "--camera", CAMERA, "--ceiling", "2.7")
    assert result.returncode == 0, result.stderr  # every image was read
    first, second = lines(result.stdout)
    assert first["ok"] is False and "aspect ratio" in first["reason"] and second["ok"] is True
