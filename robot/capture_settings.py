"""What a camera source string asks for: its kind and target, and the capture options after its ``#``.

``parse_camera_spec("0#width=640&fps=30")`` -> ``CameraSpec("device", 0, {"width": "640", "fps": "30"})``;
``capture_settings(options, **defaults)`` turns the options (strings) and the keyword defaults into
``CaptureSettings``, whose fields are declared once (type, bounds, default, doc: swarm.core.fields)
and validated by the same engine as every config: an option's name is one of its fields, and a bad
value is a ConfigError naming the source, the option and the value.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from typing import Annotated, Any, Literal

from swarm.core.errors import ConfigError
from swarm.core.fields import FINITE, FieldError, Meta, at_least, convert, positive

URL_SCHEMES = ("rtsp", "rtsps", "rtmp", "http", "https", "udp", "tcp", "srt")


@dataclass(frozen=True)
class CaptureSettings:
    """Requested capture properties; None leaves the driver's default."""

    width: Annotated[int, positive("pixels")] | None = None
    height: Annotated[int, positive("pixels")] | None = None
    fps: Annotated[float, at_least(0.0, "frames per second; 0: unpaced (file and folder)")] | None = None
    # "auto", or the backend's CAP_PROP_EXPOSURE value (V4L2: 100 us steps)
    exposure: Annotated[float, FINITE] | Literal["auto"] | None = None
    # e.g. "MJPG": many USB cameras reach full rate only compressed
    fourcc: Annotated[str, Meta(min_length=4, max_length=4, description="4 characters (e.g. MJPG)")] | None = None
    grey: bool = True  # the beacon locators take mono8
    latency: Annotated[float, at_least(0.0, "s from exposure to read() returning, subtracted from the stamp")] = 0.0
    loop: bool = False  # file and folder: start again at the end


OPTION_KEYS = tuple(f.name for f in fields(CaptureSettings))


@dataclass(frozen=True)
class CameraSpec:
    """A parsed camera source: ``kind`` is device, url, gst, file or folder."""

    kind: str
    target: int | str
    options: dict[str, str] = field(default_factory=dict)


def parse_camera_spec(spec: str) -> CameraSpec:
    """Split a source string into kind, target and ``#key=value&...`` options; ConfigError if bad."""
    text, _, opts = spec.strip().partition("#")
    options: dict[str, str] = {}
    for item in filter(None, opts.split("&")):
        key, eq, value = item.partition("=")
        if not eq or key not in OPTION_KEYS:
            raise ConfigError(f"camera {spec!r}: bad option {item!r} (options: {', '.join(OPTION_KEYS)}, "
                              "as #key=value&key=value)")
        options[key] = value
    if not text:
        raise ConfigError("camera source is empty (e.g. 0, /dev/video0, rtsp://..., file:clip.mp4, folder:DIR)")
    if text == "sim":
        raise ConfigError("camera 'sim' is the simulator's frames: it comes with the robot daemon's zenoh session "
                          "(robot.sim_hardware), not from open_camera")
    scheme, colon, rest = text.partition(":")
    if colon and scheme in ("file", "folder", "gst"):
        if not rest:
            raise ConfigError(f"camera {spec!r}: nothing after {scheme}:")
        return CameraSpec(scheme, rest, options)
    if colon and rest.startswith("//") and scheme.lower() in URL_SCHEMES:
        return CameraSpec("url", text, options)
    if text.isdigit():
        return CameraSpec("device", int(text), options)
    if text.startswith("/dev/"):
        return CameraSpec("device", text, options)
    if os.path.isdir(text):
        return CameraSpec("folder", text, options)
    if os.path.isfile(text):
        return CameraSpec("file", text, options)
    raise ConfigError(f"camera source {spec!r}: not a device index, /dev path, stream URL "
                      f"({', '.join(URL_SCHEMES)}), existing file or folder, gst:, file: or folder: source")


def capture_settings(spec: str, options: dict[str, str], **defaults: Any) -> CaptureSettings:
    """``options`` (strings, from the spec) over ``defaults`` (typed; None: unset), validated as
    CaptureSettings; ConfigError naming the spec, the option and the value."""
    data = {k: v for k, v in defaults.items() if v is not None} | options
    try:
        out: CaptureSettings = convert(data, CaptureSettings, from_strings=True)
    except FieldError as exc:
        raise ConfigError(exc.problem.message(f"camera {spec!r}")) from None
    return out
