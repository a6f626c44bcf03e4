"""``swarm observe VIDEO``: LED tracking and identification over a video file, offline.

    swarm observe clip.mp4 --keys KEYS.yaml --homography H.yaml --out TRACKS.jsonl
                  [--annotated OUT.mp4] [--colours COLOURS.yaml] [--fps FPS]

Writes one JSON object per line to TRACKS.jsonl, for each frame and each identified robot seen
in it: {"frame": 17, "id": "r2", "u": 312.4, "v": 201.9, "x": 1.203, "y": 0.551}. frame: 0-based
index in the video; u, v: LED centre (pixels); x, y: its position in G (metres) through
H_image_to_world. A robot appears from the frame in which it is identified on; an unidentified
light never appears. Frame i is taken at the container's time stamp for it where the video has
them (a gap in the stamps counts the frames the camera dropped), else at i / fps seconds, fps
from the video (or --fps).
At the end, one summary line on stderr: frames, fps processed (decoding included), robots
identified. A progress bar is shown on stderr when it is a terminal. --annotated also writes
the augmented video: the observer's overlay (each robot's id label, its heading once known, its
track history, the world frame's axes through the inverse of H) and a grey ring on every light
not identified (yet).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any

from swarm.cli.frames_ahead import POS_MSEC, FramesAhead
from swarm.errors import ConfigError

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    from observer.observer import Observer, TrackReport
    from swarm.camera import CameraInfo
    from swarm.cli.progress import Progress


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("video", metavar="VIDEO", help="video file of the overhead camera (any format OpenCV reads)")
    p.add_argument("--keys", required=True, metavar="KEYS.yaml", help="the robots' blink keys (conventions.md)")
    p.add_argument("--homography", required=True, metavar="H.yaml", help="H_image_to_world YAML (conventions.md)")
    p.add_argument("--out", required=True, metavar="TRACKS.jsonl", help="where to write the tracks, one JSON line each")
    p.add_argument("--annotated", metavar="OUT.mp4",
                   help="also write the augmented video: ids, headings, track history, world axes (mp4v)")
    p.add_argument("--colours", "--colors", metavar="COLOURS.yaml",
                   help="colour classifier from `swarm observer calibrate-colors` (default: blue when B > G)")
    p.add_argument("--fps", type=float, metavar="FPS", help="frame rate, when the video's own is missing or wrong")
    p.add_argument("--camera-file", metavar="CAMERA.yaml",
                   help="the camera's lens (camera_info YAML, from `swarm calibrate camera`): H_image_to_world is then "
                        "on undistorted pixels; u, v stay the video's own pixels")


@dataclass
class ObserveSummary:
    frames: int = 0
    seconds: float = 0.0
    lines: int = 0
    identified: set[str] = field(default_factory=set)

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


def track_line(frame: int, r: TrackReport) -> str:
    """The contract's JSON line for one identified robot in one frame (ids need no escaping)."""
    return (f'{{"frame":{frame},"id":"{r.id}","u":{r.u:.3f},"v":{r.v:.3f},'
            f'"x":{r.x:.5f},"y":{r.y:.5f}}}\n')


def open_video(path: str) -> tuple[object, float, int, tuple[int, int]]:
    """An opened cv2.VideoCapture with its fps, frame count and size; ConfigError if unreadable."""
    import os

    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # FFmpeg's own complaints: the error below says it
    import cv2

    if not os.path.isfile(path):
        raise ConfigError(f"{path}: no such video file")
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        raise ConfigError(f"{path}: cannot read video (not a video file OpenCV can decode)")
    width, height = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    if width <= 0 or height <= 0:
        cap.release()
        raise ConfigError(f"{path}: cannot read video (no frame size)")
    return cap, float(cap.get(cv2.CAP_PROP_FPS) or 0.0), int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0), (width, height)


class Annotator:
    """Draws each frame of ``--annotated``: the observer's overlay (id labels, headings, the world
    frame's axes, each robot's track history) plus a grey ring on every unidentified light."""

    def __init__(self, H_image_to_world: npt.ArrayLike, history_length: int = 60,
                 lens: CameraInfo | None = None) -> None:
        from collections import deque

        from observer.overlay import OverlaySettings

        self.H = H_image_to_world
        self.lens = lens
        self.settings = OverlaySettings(history_length=history_length)
        self._history: dict[str, deque[tuple[float, float]]] = {}
        self._deque = deque

    def __call__(self, frame: npt.NDArray[np.uint8], reports: list[TrackReport]) -> npt.NDArray[np.uint8]:
        import cv2

        from observer.overlay import draw_overlay

        for r in reports:
            if r.id is not None:
                self._history.setdefault(r.id, self._deque(maxlen=self.settings.history_length)).append((r.u, r.v))
        shown = [r for r in reports if r.id is not None]
        out = draw_overlay(frame, H_image_to_world=self.H, robots=shown, settings=self.settings,
                           history={rid: list(h) for rid, h in self._history.items()}, lens=self.lens)
        for r in reports:
            if r.id is None:
                cv2.circle(out, (round(r.u), round(r.v)), 6, (128, 128, 128), 1, cv2.LINE_AA)
        return out


class VideoClock:
    """Capture times of a video's frames (s): the container's time stamps where it has them (a gap
    in them is frames the camera dropped), else frame index / fps. A stamp that is missing, not
    finite or not after the previous one falls back to the index, kept after the last good stamp."""

    def __init__(self, fps: float) -> None:
        self.fps = fps
        self._last: float | None = None
        self.stamped = 0  # frames timed by the container

    def time(self, index: int, pos_msec: float) -> float:
        by_index = index / self.fps
        t = pos_msec / 1e3
        if index > 0 and math.isfinite(t) and t > 0 and (self._last is None or t > self._last):
            self._last = t
            self.stamped += 1
            return t
        t = by_index if self._last is None else max(by_index, self._last + 1.0 / self.fps)
        self._last = t
        return t


@contextlib.contextmanager
def _frames_in_turn(cap: object) -> Iterator[Iterator[tuple[Any, float]]]:
    """``(frame, pos_msec)`` of an opened capture, each decoded when asked for (as FramesAhead yields them)."""
    def frames() -> Iterator[tuple[Any, float]]:
        while True:
            ok, frame = cap.read()  # type: ignore[attr-defined]
            if not ok:
                return
            yield frame, float(cap.get(POS_MSEC))  # type: ignore[attr-defined]

    yield frames()


def observe_video(cap: object, observer: Observer, out: IO[str], *, fps: float, stop: threading.Event | None = None,
                  progress: Progress | None = None, annotated: object | None = None,
                  annotate: Annotator | None = None, ahead: bool = True) -> ObserveSummary:
    """Run ``observer`` over every frame of an opened cv2.VideoCapture; write the contract's lines to ``out``.

    Frames are decoded ahead on another thread (``FramesAhead``), so decoding overlaps tracking;
    ``ahead=False`` decodes each frame in turn on this one (what one core gives).
    ``annotated``: an opened cv2.VideoWriter that gets every frame as drawn by ``annotate``.
    The summary's ``seconds`` include decoding, tracking and writing.
    """
    summary = ObserveSummary()
    clock = VideoClock(fps)
    write = out.write
    start = time.perf_counter()
    frame_no = 0
    with FramesAhead(cap) if ahead else _frames_in_turn(cap) as frames:
        for frame, pos_msec in frames:
            if stop is not None and stop.is_set():
                break
            reports = observer.process(frame, clock.time(frame_no, pos_msec))
            for r in reports:
                if r.identified:
                    write(track_line(frame_no, r))
                    summary.lines += 1
                    summary.identified.add(str(r.id))
            if annotated is not None:
                drawn = annotate(frame, reports) if annotate is not None else frame
                annotated.write(drawn)  # type: ignore[attr-defined]
            frame_no += 1
            if progress is not None:
                progress.step()
    summary.frames = frame_no
    summary.seconds = time.perf_counter() - start
    return summary


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    import cv2

    from observer.cli import load_lens
    from observer.colours import load_colours
    from observer.homography import load_homography
    from observer.keys import load_keys
    from observer.observer import Observer, ObserverParams
    from swarm.cli.progress import Progress

    keys = load_keys(args.keys)
    H = load_homography(args.homography)
    colours = load_colours(args.colours) if args.colours else None
    lens = load_lens(args.camera_file)
    if args.fps is not None and not args.fps > 0:
        raise ConfigError(f"--fps must be a positive frame rate, got {args.fps}")
    cap, video_fps, count, (width, height) = open_video(args.video)
    fps = args.fps or video_fps
    if not fps > 0 or fps != fps:
        raise ConfigError(f"{args.video}: the video gives no frame rate; pass --fps")
    made_for = sorted({k.fps for k in keys if k.fps is not None and abs(k.fps - fps) > 0.01 * fps})
    if made_for:
        print(f"swarm observe: warning: keys made for {made_for} fps, the video runs at {fps:g} fps "
              "(blink codes count camera frames)", file=sys.stderr)
    writer = None
    try:
        try:
            out = open(args.out, "w")  # noqa: SIM115 - closed in finally
        except OSError as exc:
            raise ConfigError(f"{args.out}: cannot write tracks ({exc.strerror})") from None
        try:
            if args.annotated:
                writer = cv2.VideoWriter(args.annotated, cv2.VideoWriter.fourcc(*"mp4v"), fps, (width, height))
                if not writer.isOpened():
                    raise ConfigError(f"{args.annotated}: cannot write an mp4v video there")
            observer = Observer(keys=keys, H_image_to_world=H, colours=colours, params=ObserverParams(fps=fps),
                                lens=lens)
            progress = Progress(count, "observe")
            summary = observe_video(cap, observer, out, fps=fps, stop=stop, progress=progress, annotated=writer,
                                    annotate=Annotator(H, lens=lens) if writer is not None else None)
            progress.close()
        finally:
            out.close()
    finally:
        cap.release()  # type: ignore[attr-defined]
        if writer is not None:
            writer.release()
    if summary.frames == 0:
        raise ConfigError(f"{args.video}: cannot read video (no frame could be decoded)")
    named = " ".join(sorted(summary.identified, key=lambda i: [k.id for k in keys].index(i)))
    print(f"swarm observe: {summary.frames} frames, {summary.fps:.0f} fps processed, "
          f"{len(summary.identified)} of {len(keys)} robots identified{': ' + named if named else ''}; "
          f"{summary.lines} lines to {args.out}", file=sys.stderr)
