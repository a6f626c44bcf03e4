"""robot.cameras: source specs, image folder and video file sources, and a live camera that is missing,
disappears and comes back (an injected capture: no hardware)."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from robot.cameras import (
    CameraSpec,
    CaptureSettings,
    ImageFolderCamera,
    OpenCVCamera,
    VideoFileCamera,
    open_camera,
    parse_camera_spec,
)
from robot.capture_settings import capture_settings
from robot.replay_cameras import _Pacer
from swarm.core.camera_feed import Frame
from swarm.core.errors import ConfigError
from swarm.core.testing import wait_until


@pytest.mark.parametrize(
    ("spec", "kind", "target", "options"),
    [
        ("0", "device", 0, {}),
        ("2#width=640&height=480&fps=30&exposure=auto", "device", 2,
         {"width": "640", "height": "480", "fps": "30", "exposure": "auto"}),
        ("/dev/video2", "device", "/dev/video2", {}),
        ("rtsp://cam.local:554/stream1", "url", "rtsp://cam.local:554/stream1", {}),
        ("http://10.0.0.2/mjpg#fps=15", "url", "http://10.0.0.2/mjpg", {"fps": "15"}),
        ("gst:v4l2src ! videoconvert ! appsink", "gst", "v4l2src ! videoconvert ! appsink", {}),
        ("file:clip.mp4#loop=1", "file", "clip.mp4", {"loop": "1"}),
        ("folder:/data/frames", "folder", "/data/frames", {}),
    ],
)
def test_specs(spec: str, kind: str, target: int | str, options: dict[str, str]) -> None:
    assert parse_camera_spec(spec) == CameraSpec(kind, target, options)


def test_bare_paths_are_folders_and_files(tmp_path: Path) -> None:
    clip = tmp_path / "clip.avi"
    clip.write_bytes(b"")
    assert parse_camera_spec(str(tmp_path)).kind == "folder"
    assert parse_camera_spec(str(clip)).kind == "file"


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("", "empty"),
        ("sim", "simulator's frames"),
        ("0#widht=640", "bad option 'widht=640'"),
        ("/no/such/thing", "not a device index"),
        ("file:", "nothing after file:"),
    ],
)
def test_bad_specs(spec: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        parse_camera_spec(spec)


@pytest.mark.parametrize(("spec", "needle"), [("0#width=-3", "'0#width=-3': width: must be positive, got -3"),
                                               ("0#exposure=dark", "exposure: expected a number or auto, got 'dark'"),
                                               ("0#grey=maybe", "grey: expected true or false"),
                                               ("0#fps=-1", "fps: must be >= 0.0, got -1.0"),
                                               ("0#latency=.5x", "latency: expected a number"),
                                               ("0#fourcc=MJPEG", "4 characters")])
def test_bad_options(spec: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        open_camera(spec)


def test_options_win_over_keywords_and_both_are_validated() -> None:
    settings = capture_settings("0#width=320&exposure=auto&loop=1", {"width": "320", "exposure": "auto", "loop": "1"},
                                width=640, height=480, fps=None)
    assert settings == CaptureSettings(width=320, height=480, exposure="auto", loop=True)
    with pytest.raises(ConfigError, match=r"camera '0': height: must be positive, got -480"):
        open_camera("0", height=-480)


@pytest.mark.skipif(cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER), reason="this OpenCV has GStreamer")
def test_gstreamer_without_the_backend_is_a_clear_error() -> None:
    with pytest.raises(ConfigError, match="no GStreamer backend"):
        open_camera("gst:videotestsrc ! appsink")


def write_images(folder: Path, n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    images = []
    for i in range(n):
        image = rng.integers(0, 256, (48, 64), dtype=np.uint8)
        cv2.imwrite(str(folder / f"f{i:03d}.png"), cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))  # stored in colour
        images.append(image)
    return images


def read_all(camera: Any, n: int, timeout: float = 1.0) -> list[Frame]:
    frames = []
    deadline = time.monotonic() + 5.0
    while len(frames) < n and time.monotonic() < deadline and not getattr(camera, "finished", False):
        frame = camera.read(timeout)
        if frame is not None:
            frames.append(frame)
    return frames


def test_image_folder_in_name_order_grey_with_unreadable_files_skipped(tmp_path: Path) -> None:
    images = write_images(tmp_path, 3)
    (tmp_path / "f001b.png").write_bytes(b"not an image")
    (tmp_path / "notes.txt").write_text("ignored: not an image suffix")
    camera = open_camera(f"folder:{tmp_path}#fps=0")
    assert isinstance(camera, ImageFolderCamera)
    frames = read_all(camera, 3)
    assert [f.seq for f in frames] == [0, 1, 2]
    for frame, image in zip(frames, images):
        assert frame.image.ndim == 2 and np.array_equal(frame.image, image)
    assert camera.read(0.01) is None and camera.finished
    assert camera.unreadable == 1
    camera.close()


def test_image_folder_paced_and_looping(tmp_path: Path) -> None:
    write_images(tmp_path, 2)
    camera = open_camera(str(tmp_path), fps=50.0)
    frames = read_all(camera, 5, timeout=0.1)
    assert len(frames) == 2  # no loop: the folder ends
    camera.close()
    looping = open_camera(f"{tmp_path}#loop=1&fps=50")
    frames = read_all(looping, 5)
    assert len(frames) == 5
    span = (frames[-1].t_ns - frames[0].t_ns) * 1e-9
    assert span > 3 * 0.02  # 50 fps: 4 gaps of 20 ms (a late frame may catch up by at most one period)
    looping.close()


def test_empty_or_missing_folder_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no images"):
        ImageFolderCamera(tmp_path)
    with pytest.raises(ConfigError, match="no such folder"):
        open_camera(f"folder:{tmp_path / 'nope'}")


def write_video(path: Path, n: int, fps: float) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), fps, (64, 48))
    assert writer.isOpened()
    for i in range(n):
        writer.write(np.full((48, 64, 3), 20 * i, dtype=np.uint8))
    writer.release()


def test_video_file_frames_then_the_end(tmp_path: Path) -> None:
    clip = tmp_path / "clip.avi"
    write_video(clip, 5, 100.0)
    camera = open_camera(f"file:{clip}")  # paced at the file's own 100 fps
    assert isinstance(camera, VideoFileCamera)
    frames = read_all(camera, 5)
    assert [f.seq for f in frames] == list(range(5))
    assert np.allclose([f.image.mean() for f in frames], [0, 20, 40, 60, 80], atol=2.0)  # MJPG is lossy
    assert (frames[-1].t_ns - frames[0].t_ns) * 1e-9 > 2.9 * 0.01  # paced: 4 gaps of 10 ms, one may catch up
    assert camera.read(0.01) is None and camera.finished
    camera.close()


class _SimulatedTime(threading.Event):
    """A stop event whose wait() advances a simulated clock instead of sleeping: the pacer's timing
    is then exact, whatever the machine's load."""

    def __init__(self) -> None:
        super().__init__()
        self.t = 100.0

    def now(self) -> float:
        return self.t

    def wait(self, timeout: float | None = None) -> bool:
        self.t += timeout or 0.0
        return self.is_set()


def test_a_late_reader_catches_up_by_one_frame_not_a_burst() -> None:
    """A reader that comes 50 ms late to a 100 fps replay gets one frame at once, then one per period:
    never the backlog in a burst (what a consumer of a live camera would never see)."""
    time_ = _SimulatedTime()
    pacer = _Pacer(100.0, time_, now=time_.now)
    time_.t += 0.05  # the reader is late
    out = []
    for _ in range(4):
        assert pacer.wait(1.0)
        out.append(time_.t)
        pacer.done()
    assert np.allclose(np.diff(out), [0.0, 0.01, 0.01])  # frames 0 and 1 together (the one catch-up), then paced


def test_a_reader_late_for_one_frame_does_not_slow_the_next() -> None:
    """A frame read 4 ms late (a busy scheduler) moves the next one by nothing: the pace keeps to its
    due times and does not drift slow."""
    time_ = _SimulatedTime()
    pacer = _Pacer(100.0, time_, now=time_.now)
    out = []
    for i in range(4):
        assert pacer.wait(1.0)
        if i == 1:
            time_.t += 0.004
        out.append(time_.t)
        pacer.done()
    assert np.allclose(np.array(out) - out[0], [0.0, 0.014, 0.02, 0.03])


def test_a_frame_not_due_within_the_timeout_is_not_given() -> None:
    time_ = _SimulatedTime()
    pacer = _Pacer(10.0, time_, now=time_.now)
    assert pacer.wait(1.0)
    pacer.done()
    assert not pacer.wait(0.05)  # due in 100 ms
    assert pacer.wait(0.06)  # 50 ms passed in the refused wait; 50 more is within 60 ms
    time_.set()
    assert not pacer.wait(1.0)  # closed


def test_video_file_colour_and_loop(tmp_path: Path) -> None:
    clip = tmp_path / "clip.avi"
    write_video(clip, 3, 25.0)
    camera = open_camera(f"{clip}#fps=0&loop=1&grey=0")
    frames = read_all(camera, 7)
    assert len(frames) == 7 and frames[0].image.shape == (48, 64, 3)
    camera.close()


def test_missing_video_file() -> None:
    with pytest.raises(ConfigError, match="no such file"):
        VideoFileCamera("/no/such/clip.mp4")


# --- live cameras: an injected capture ------------------------------------------------------------


class FakeDevice:
    """A camera that can be unplugged: captures opened on it deliver frames while it is present."""

    def __init__(self) -> None:
        self.present = True
        self.opens = 0
        self.props: dict[int, float] = {}
        self.lock = threading.Lock()

    def open(self, source: int | str, api: int) -> FakeCapture:
        with self.lock:
            self.opens += 1
        return FakeCapture(self)


class FakeCapture:
    def __init__(self, device: FakeDevice) -> None:
        self.device = device
        self.opened = device.present
        self.n = 0

    def isOpened(self) -> bool:  # OpenCV's name
        return self.opened

    def read(self) -> tuple[bool, Any]:
        if not (self.opened and self.device.present):
            time.sleep(0.002)  # a real failing read takes a while too
            return False, None
        time.sleep(0.005)  # ~200 fps
        self.n += 1
        return True, np.full((4, 6, 3), self.n % 256, dtype=np.uint8)

    def set(self, prop: int, value: float) -> bool:
        self.device.props[prop] = value
        return True

    def get(self, prop: int) -> float:
        return self.device.props.get(prop, 0.0)

    def getBackendName(self) -> str:  # OpenCV's name
        return "V4L2"

    def release(self) -> None:
        self.opened = False


def test_live_camera_settings_newest_frame_only_and_grey() -> None:
    device = FakeDevice()
    camera = open_camera("/dev/video0#width=640&height=480&fps=30&exposure=-6&fourcc=MJPG", open_capture=device.open)
    assert isinstance(camera, OpenCVCamera)
    try:
        frame = camera.read(2.0)
        assert frame is not None and frame.image.shape == (4, 6)
        p = device.props
        assert (p[cv2.CAP_PROP_FRAME_WIDTH], p[cv2.CAP_PROP_FRAME_HEIGHT], p[cv2.CAP_PROP_FPS]) == (640, 480, 30)
        assert p[cv2.CAP_PROP_AUTO_EXPOSURE] == 1 and p[cv2.CAP_PROP_EXPOSURE] == -6  # V4L2: 1 = manual
        assert p[cv2.CAP_PROP_FOURCC] == cv2.VideoWriter.fourcc(*"MJPG")
        wait_until(lambda: camera.counters()["skipped"] > 3, 2.0, "frames replaced by newer ones")
        later = camera.read(1.0)
        assert later is not None and later.seq > frame.seq + 1
    finally:
        camera.close()


def test_missing_device_is_retried_with_backoff() -> None:
    # a real VideoCapture on a device that does not exist: fails fast, retried, never raises
    camera = open_camera("/dev/video99", backoff_min=0.01, backoff_max=0.04)
    assert isinstance(camera, OpenCVCamera)
    try:
        wait_until(lambda: camera.counters()["open_failures"] >= 5, 3.0, "repeated open attempts")
        assert camera.backoffs[:5] == [0.01, 0.02, 0.04, 0.04, 0.04]
        assert camera.read(0.02) is None
        assert not camera.available
    finally:
        t0 = time.monotonic()
        camera.close()
        assert time.monotonic() - t0 < 0.5


def test_camera_that_disappears_is_reported_and_comes_back() -> None:
    device = FakeDevice()
    device.present = False  # not plugged in at start
    camera = OpenCVCamera("/dev/video0", open_capture=device.open, lost_after=0.1, backoff_min=0.01, backoff_max=0.05)
    try:
        wait_until(lambda: camera.counters()["open_failures"] >= 2, 2.0, "open attempts while absent")
        device.present = True
        first = camera.read(2.0)
        assert first is not None and camera.available
        device.present = False  # unplugged while streaming
        wait_until(lambda: camera.counters()["losses"] == 1, 2.0, "the loss reported")
        assert not camera.available
        failures = camera.counters()["open_failures"]
        wait_until(lambda: camera.counters()["open_failures"] > failures, 2.0, "reopen attempts")
        device.present = True
        wait_until(lambda: camera.counters()["reconnects"] == 1, 2.0, "the camera back")
        wait_until(lambda: (f := camera.read(0.2)) is not None and f.seq > first.seq, 2.0, "frames again")
        assert camera.counters()["read_failures"] > 0
    finally:
        camera.close()
