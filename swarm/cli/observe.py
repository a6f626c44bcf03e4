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
import sys
import threading

import cv2

from observer.blink_codes import load_blink_codes
from observer.cli import load_lens
from observer.colours import load_colours
from observer.homography import load_homography
from observer.observer import Observer, ObserverParams
from observer.video import Annotator, observe_video, open_video
from swarm.core.errors import ConfigError
from swarm.core.progress import Progress


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("video", metavar="VIDEO", help="video file of the overhead camera (any format OpenCV reads)")
    p.add_argument("--keys", required=True, metavar="KEYS.yaml",
                   help="the keys file: the robots' blink codes (conventions.md)")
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


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    codes = load_blink_codes(args.keys)
    H = load_homography(args.homography)
    colours = load_colours(args.colours) if args.colours else None
    lens = load_lens(args.camera_file)
    if args.fps is not None and not args.fps > 0:
        raise ConfigError(f"--fps must be a positive frame rate, got {args.fps}")
    cap, video_fps, count, (width, height) = open_video(args.video)
    fps = args.fps or video_fps
    if not fps > 0 or fps != fps:
        raise ConfigError(f"{args.video}: the video gives no frame rate; pass --fps")
    made_for = sorted({k.fps for k in codes if k.fps is not None and abs(k.fps - fps) > 0.01 * fps})
    if made_for:
        print(f"swarm observe: warning: blink codes made for {made_for} fps, the video runs at {fps:g} fps "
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
            observer = Observer(codes=codes, H_image_to_world=H, colours=colours, params=ObserverParams(fps=fps),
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
    named = " ".join(sorted(summary.identified, key=lambda i: [k.id for k in codes].index(i)))
    print(f"swarm observe: {summary.frames} frames, {summary.fps:.0f} fps processed, "
          f"{len(summary.identified)} of {len(codes)} robots identified{': ' + named if named else ''}; "
          f"{summary.lines} lines to {args.out}", file=sys.stderr)
