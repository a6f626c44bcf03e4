"""`swarm coverage` as a real process: one JSON line, a valid PNG, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from swarm.core.camera import CameraInfo, dump_camera_info
from swarm.core.testing import swarm_cli

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_reference_setting_prints_json_and_draws_a_png(tmp_path: Path) -> None:
    out = tmp_path / "coverage.png"
    result = swarm_cli("coverage", "--plot", str(out))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 1
    summary = json.loads(lines[0])
    assert {"area_m2", "x_extent_m", "y_extent_m", "ellipse_axes_m", "centre", "camera", "ceiling",
            "h_cam"} <= summary.keys()
    assert summary["area_m2"] == pytest.approx(3.30, abs=0.05)
    assert summary["x_extent_m"] == pytest.approx(2.0, abs=0.05)
    assert summary["y_extent_m"] == pytest.approx(2.14, abs=0.05)
    major, minor = summary["ellipse_axes_m"]
    assert major >= minor > 1.5
    assert summary["centre"][1] == pytest.approx(0.0, abs=1e-6)
    assert (summary["ceiling"], summary["h_cam"], summary["criterion"]) == (2.7, 0.07, "full-turn")
    assert summary["camera"].endswith("reference_640x480.yaml")
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 300 and image.shape[1] > 300


def test_camera_file_and_flags(tmp_path: Path) -> None:
    cam = tmp_path / "cam.yaml"
    cam.write_text(dump_camera_info(CameraInfo.reference(320, 240, h_cam=0.10)))
    result = swarm_cli("coverage", "--camera", str(cam), "--ceiling", "2.2", "--beacon", "0.30,0.20,0.03",
                       "--criterion", "any-heading", "--step", "0.05", "--headings", "36")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert (summary["camera"], summary["ceiling"], summary["h_cam"]) == (str(cam), 2.2, 0.10)
    assert (summary["criterion"], summary["headings"], summary["step"]) == ("any-heading", 36, 0.05)
    assert summary["area_m2"] > 4.0


@pytest.mark.parametrize(
    ("args", "code", "needle"),
    [
        (["--beacon", "0.45,0.30"], 1, "ConfigError: beacon geometry '0.45,0.30' must be A,B,R"),
        (["--ceiling", "-2"], 1, "--ceiling must be a positive number"),
        (["--camera", "/nonexistent/cam.yaml"], 1, "CameraFileError"),
        (["--headings", "many"], 2, "argument --headings: invalid int value"),
    ],
)
def test_bad_input_is_one_clear_line(args: list[str], code: int, needle: str) -> None:
    result = swarm_cli("coverage", *args)
    assert result.returncode == code, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert needle in lines[0]
    assert result.stdout == ""
