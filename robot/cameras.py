"""Real cameras behind the ``Camera`` port: OpenCV live captures, a video file, an image folder.

``open_camera(spec)`` picks one from a source string (``RobotConfig.camera``)::

    0, 2                      device index (cv2.VideoCapture(index))
    /dev/video2               device path (V4L2 on Linux)
    rtsp://host/stream        network stream (FFmpeg); also rtsps, rtmp, http(s), udp, tcp, srt
    gst:v4l2src ! ... ! appsink   a GStreamer pipeline (needs an OpenCV built with GStreamer)
    file:clip.mp4             a video file, replayed at its own frame rate (a bare file path too)
    folder:/path/to/frames    the images of a folder in name order, at 10 fps (a bare folder path too)

Options follow a ``#``: ``0#width=640&height=480&fps=30&exposure=-6`` (``exposure=auto`` for
automatic; a number is the backend's CAP_PROP_EXPOSURE unit, for V4L2 100 us steps), ``fourcc=MJPG``,
``grey=0`` (keep colour), ``latency=0.02`` (seconds subtracted from the stamp), ``loop=1`` (file and
folder), ``fps=0`` (file and folder: no pacing). Options in the spec win over keyword arguments.

The options are ``robot.capture_settings.CaptureSettings``' fields, validated like every config
(a bad one names the spec, the option and the value). A live camera (``robot.live_camera``) is
read on its own thread and reopened with backoff when lost; a file or folder
(``robot.replay_cameras``) is paced at its frame rate.
"""

from __future__ import annotations

import logging
import sys
import time

import cv2

from robot.capture_settings import CameraSpec, CaptureSettings, capture_settings, parse_camera_spec
from robot.hardware import Camera
from robot.live_camera import Clock, OpenCapture, OpenCVCamera, open_videocapture
from robot.replay_cameras import ImageFolderCamera, VideoFileCamera
from swarm.core.errors import ConfigError

__all__ = ["CameraSpec", "CaptureSettings", "ImageFolderCamera", "OpenCVCamera", "VideoFileCamera", "open_camera",
           "parse_camera_spec"]


def open_camera(
    spec: str,
    *,
    width: int | None = None,
    height: int | None = None,
    fps: float | None = None,
    exposure: float | str | None = None,
    grey: bool = True,
    clock: Clock = time.time_ns,
    log: logging.Logger | None = None,
    lost_after: float = 1.0,
    backoff_min: float = 0.5,
    backoff_max: float = 5.0,
    open_capture: OpenCapture = open_videocapture,
) -> Camera:
    """The camera a source string names (module docstring); ConfigError for a bad or unusable one."""
    parsed = parse_camera_spec(spec)
    settings = capture_settings(spec, parsed.options, width=width, height=height, fps=fps, exposure=exposure, grey=grey)
    if parsed.kind == "file":
        return VideoFileCamera(str(parsed.target), settings=settings, clock=clock, log=log)
    if parsed.kind == "folder":
        return ImageFolderCamera(str(parsed.target), settings=settings, clock=clock, log=log)
    api = cv2.CAP_ANY
    if parsed.kind == "gst":
        if not cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER):
            raise ConfigError(f"camera {spec!r}: this OpenCV build has no GStreamer backend (the PyPI wheels have "
                              "none); use a device index, path or URL, or an OpenCV built with GStreamer")
        api = cv2.CAP_GSTREAMER
    elif parsed.kind == "url":
        api = cv2.CAP_FFMPEG
    elif isinstance(parsed.target, str) and sys.platform.startswith("linux"):
        api = cv2.CAP_V4L2
    return OpenCVCamera(parsed.target, api=api, settings=settings, lost_after=lost_after, backoff_min=backoff_min,
                        backoff_max=backoff_max, clock=clock, open_capture=open_capture, log=log)
