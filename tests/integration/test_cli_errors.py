"""Bad flags and files: one clear line on stderr and a non-zero exit, before anything starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from swarm.core.testing import free_port, swarm_cli


@pytest.mark.parametrize(
    ("args", "code", "needle"),
    [
        (["robot", "--id", "r1", "--bogus"], 2, "unrecognized arguments: --bogus"),
        (["robot"], 2, "the following arguments are required: --id"),
        (["robot", "--id", "bad id"], 1, "invalid robot id"),
        (["robot", "--id", "r1", "--camera-file", "/nonexistent/cam.yaml"], 1, "CameraFileError"),
        (["robot", "--id", "r1", "drive.vmax=0.1"], 1, "drive.vmax: unknown field"),
        (["robot", "--id", "r1", "drive.v_max=fast"], 1, "drive.v_max: expected a number"),
        (["robot", "--id", "r1", "--config", "/nonexistent.yaml"], 1, "cannot read config file"),
        (["navigator", "--id", "n1", "a=0.3", "b=0.35"], 1, "must differ from the legs"),
        (["sim", "camera_hz=.nan"], 1, "expected a finite number"),
        (["sim", "camera_hz=fast"], 1, "camera_hz: expected a number"),
        (["sim", "camera_hz=0"], 1, "camera_hz: must be positive"),
        (["sim", "robots=[r1,r1]"], 1, "duplicate ids"),
        (["sim", "overhead.drop_rate=0.9"], 1, "overhead.drop_rate must be in [0, 0.5)"),
        (["sim", "--profile", "ideal", "overhead.jpeg_quality=101"], 1, "overhead.jpeg_quality must be 1..100"),
        (["sim", "profile=dreamy"], 1, "profile: expected one of realistic, ideal"),
        (["sim", "--profile", "dreamy"], 2, "invalid choice: 'dreamy'"),
        (["robot", "--id", "r1", "drive.control_period=-1"], 1, "drive.control_period: must be positive"),
        (["robot", "--id", "r1", "beacon.ceiling=0.05"], 1, "must be above the camera"),
        (["send", "r1", "velocity", "0.1", "0", "--rate", "2"], 1, "--rate must be at least 5"),
        (["locate", "x.png", "--camera", "swarm/core/data/reference_640x480.yaml", "--ceiling", "inf"], 1,
         "--ceiling must be"),
        (["send", "r1", "velocity", "0.1"], 1, "takes V W"),
        (["up", "--robots", "0"], 1, "--robots must be between 1 and 64"),
        (["up", "--listen", "udp/1.2.3.4"], 1, "tcp/HOST:PORT"),
        (["router", "--zenoh-config", "/nonexistent.json5"], 1, "no such file"),
        (["observer", "run", "--keys", "/nonexistent.yaml", "--homography", "/x.yaml"], 1, "cannot read keys file"),
        (["observer"], 2, "required: SUBCOMMAND"),
        (["observer", "run", "--keys", "/k.yaml", "--homography", "/h.yaml", "--http", "127.0.0.1:0",
          "--http-commands"], 1, "--http-commands: a page that commands robots needs a login, on loopback too"),
        (["observer", "run", "--keys", "/k.yaml", "--homography", "/h.yaml", "--http", "127.0.0.1:0",
          "--http-cert", "/c.pem"], 1, "--http-cert and --http-key go together"),
    ],
)
def test_bad_input_is_one_clear_line(args: list[str], code: int, needle: str) -> None:
    result = swarm_cli(*args)
    assert result.returncode == code, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert needle in lines[0]
    assert "Traceback" not in result.stderr


def test_bad_camera_file_content(tmp_path: Path) -> None:
    bad = tmp_path / "cam.yaml"
    bad.write_text("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [1, 2]}\n")
    result = swarm_cli("robot", "--id", "r1", "--camera-file", str(bad))
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "camera_matrix.data must have 9 numbers" in result.stderr


def test_client_without_router_fails_clearly() -> None:

    result = swarm_cli("ls", "--connect", f"tcp/127.0.0.1:{free_port()}", timeout=30)
    assert result.returncode == 1
    assert "ConnectError" in result.stderr and "swarm router" in result.stderr
