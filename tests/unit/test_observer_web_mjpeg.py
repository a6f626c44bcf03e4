"""The page's JPEG path (observer.web.mjpeg): parts written and read back, the stream's order, the
latest frame shared between the observer and its viewers, and the page's own files."""

from __future__ import annotations

import fnmatch
import io
import threading
from pathlib import Path

import numpy as np
import pytest

from observer.web.assets import STATIC, load_static
from observer.web.mjpeg import LatestFrame, encode_jpeg, mjpeg_part, mjpeg_stream, read_mjpeg_part


def test_parts_round_trip() -> None:
    jpeg = encode_jpeg(np.full((48, 64, 3), 90, np.uint8), 80)
    assert jpeg is not None and jpeg[:2] == b"\xff\xd8"
    stream = io.BytesIO(mjpeg_part(jpeg, 123) + mjpeg_part(b"\xff\xd8second", 456))
    first, second = read_mjpeg_part(stream), read_mjpeg_part(stream)
    assert first is not None and second is not None
    assert first[1] == jpeg and first[0]["x-frame-time"] == "123" and first[0]["content-type"] == "image/jpeg"
    assert second == ({"content-type": "image/jpeg", "content-length": "8", "x-frame-time": "456"}, b"\xff\xd8second")
    assert read_mjpeg_part(stream) is None
    with pytest.raises(ValueError, match="boundary"):
        read_mjpeg_part(io.BytesIO(b"HTTP/1.1 200 OK\r\n"))


def test_the_stream_sends_the_latest_then_each_newer_frame_until_closed() -> None:
    frames = LatestFrame()
    assert frames.latest() == (0, None, 0) and frames.size == (0, 0) and not frames.has_frame
    frames.put(b"one", 1, (64, 48))
    parts = mjpeg_stream(frames, poll_s=0.05)
    assert next(parts) == mjpeg_part(b"one", 1)
    timer = threading.Timer(0.1, frames.put, (b"two", 2, (64, 48)))
    timer.start()
    assert next(parts) == mjpeg_part(b"two", 2)  # waits for it: not the same frame again
    timer.join()
    frames.close()
    assert list(parts) == []
    assert frames.size == (64, 48) and frames.watched_within(1.0)


def test_the_page_files_are_package_data() -> None:
    files = load_static()
    assert set(files) == set(STATIC)
    html, ctype = files["/"]
    assert ctype.startswith("text/html") and files["/index.html"] == files["/"]
    assert b'href="app.css"' in html and b'src="app.js"' in html and b"stream.mjpg" in html
    assert files["/app.js"][1].startswith("text/javascript") and b"state.json" in files["/app.js"][0]
    assert files["/app.css"][1].startswith("text/css") and b"#video" in files["/app.css"][0]


def test_every_static_file_is_in_the_package_data() -> None:
    """A file added to static/ but not to pyproject's package-data works in an editable install only."""
    tomllib = pytest.importorskip("tomllib")
    root = Path(__file__).parents[2]
    globs = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["observer.web"]
    for path in (root / "observer" / "web" / "static").iterdir():
        assert any(fnmatch.fnmatch(f"static/{path.name}", g) for g in globs), f"{path.name} is not package data"
