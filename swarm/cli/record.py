"""``swarm record -o run.mcap [KEYEXPR ...]``: every sample on the keys, into an MCAP file.

    swarm record -o run.mcap                                  # everything under the prefix (swarm/**)
    swarm record -o poses.mcap 'swarm/robot/*/pose/**' 'swarm/sim/truth/*' --duration 60

Each sample is kept with its key, capture time (its message's t), receive time and zenoh
encoding. msgpack messages are written as JSON with their JSON schema, camera frames as images
(foxglove.RawImage, or lossless PNG with --images png), so Foxglove and Lichtblick open the file,
show the cameras and plot the poses; `swarm replay` puts the very same bytes back on zenoh. A progress line on stderr
(samples, bytes, drops); Ctrl-C or SIGTERM closes the file cleanly, and a file whose recorder was
killed is readable up to its last second. docs/recording.md has the file's layout.
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path

from swarm.core.errors import ConfigError
from swarm.core.keys import Keys
from swarm.core.progress import StatusLine
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args
from swarm.recording.channels import IMAGE_MODES
from swarm.recording.recorder import record
from swarm.recording.run_writer import COMPRESSIONS, RunWriter


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("keyexprs", nargs="*", metavar="KEYEXPR",
                   help="key expressions to record (default: everything under the prefix, e.g. swarm/**)")
    p.add_argument("-o", "--output", required=True, metavar="RUN.mcap", help="the MCAP file to write (overwritten)")
    p.add_argument("--duration", type=float, default=0.0, metavar="S", help="stop after S seconds (default: Ctrl-C)")
    p.add_argument("--count", type=int, default=0, metavar="N", help="stop after N samples (default: no limit)")
    p.add_argument("--images", choices=IMAGE_MODES, default="raw",
                   help="camera frames as foxglove.RawImage (raw, default: cheap) or foxglove.CompressedImage "
                        "(png: lossless, half the bytes, ~13 ms per 640x480 frame to encode); both replay exactly")
    p.add_argument("--no-scenes", action="store_true",
                   help="no foxglove.SceneUpdate of each viz sample on {key}/scene and no FrameTransform of each "
                        "global pose on /tf (written by default, for Foxglove's 3D panel)")
    p.add_argument("--compression", choices=tuple(COMPRESSIONS), default="lz4",
                   help="chunk compression: lz4 (default: fast), zstd (smaller files, half the speed), none")
    p.add_argument("--quiet", action="store_true", help="no progress line, only the summary")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    if args.duration < 0 or args.count < 0:
        raise ConfigError("--duration and --count must not be negative")
    zopts = zenoh_options_from_args(args)
    keyexprs = list(args.keyexprs) or [f"{Keys(zopts.prefix).prefix}/**"]
    out = Path(args.output)
    if out.is_dir():
        raise ConfigError(f"--output {out} is a folder: give a file name, e.g. {out / 'run.mcap'}")
    status = StatusLine(args.quiet)

    with open_session(zopts, "tool", retry_for=2.0) as session:
        try:
            stream = out.open("wb")
        except OSError as exc:
            raise ConfigError(f"cannot write {out}: {exc.strerror}") from None
        with stream:
            writer = RunWriter(stream, Keys(zopts.prefix), recorded=" ".join(keyexprs), images=args.images,
                               compression=args.compression, scenes=not args.no_scenes)
            stats = record(session, keyexprs, writer, stop, duration_s=args.duration, max_samples=args.count,
                           progress=lambda s: status.show(s.line()))
    status.close()
    print(f"{out}: {stats.line()}", file=sys.stderr)
