"""``swarm eval run.mcap``: the source paper's localization errors of a recorded run.

    swarm eval run.mcap                                # truth from the run's sim/truth (the simulator)
    swarm eval run.mcap --truth mocap.csv --out eval/  # truth from a motion-capture system

Per robot and trial (a trial is one task the robot reported on robot/{id}/task, e.g. a trajectory
driven once; the whole run for a robot that reported none): E_pos (Duan eq. 10, cm) and E_ang
(eq. 11, degrees) of its served global poses against the truth at each pose's time: mean,
variance, min, max and 90th percentile, in the layout of the paper's Tables 1-3. Prints the
Markdown table; --out DIR also writes eval.md, eval.csv and the figures (trajectories against
truth, error histograms, error against distance from the beacon's origin, errors over time).
The motion-capture CSV's format is in docs/recording.md.
"""

from __future__ import annotations

import argparse
import threading
from pathlib import Path

from swarm.core.errors import ConfigError, RunFileError
from swarm.core.keys import Keys
from swarm.core.progress import Progress
from swarm.recording.evaluation import csv_text, evaluate, markdown, table_rows
from swarm.recording.run_reader import RunReader
from swarm.recording.run_tracks import read_mocap_csv, read_run_tracks


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", metavar="RUN.mcap", help="a file written by `swarm record`")
    p.add_argument("--truth", default="sim", metavar="sim|MOCAP.csv",
                   help="the true poses: the run's own sim/truth samples (default) or a motion-capture CSV")
    p.add_argument("--out", metavar="DIR", help="also write eval.md, eval.csv and the figures (PNG) here")
    p.add_argument("--fixes-only", action="store_true",
                   help="score only poses computed from a beacon fix (not those carried on odometry)")
    p.add_argument("--tasks", metavar="KIND,...",
                   help="only trials of these task kinds (e.g. trajectory: the paper's runs, not the drives back)")
    p.add_argument("--prefix", default="swarm", help="the run's key prefix (default: swarm)")


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    reader = RunReader(args.recording)
    keys = Keys(args.prefix)
    bar = Progress(Path(args.recording).stat().st_size, "reading", min_total=10_000_000)  # for files over 10 MB

    def step() -> None:
        if reader.bytes_read > bar.done:
            bar.step(reader.bytes_read - bar.done)
    run = read_run_tracks(reader, keys, fixes_only=args.fixes_only, progress=step)
    bar.close()
    truth = None if args.truth == "sim" else read_mocap_csv(args.truth)
    if not run.poses:
        raise RunFileError(f"{args.recording}: no robot/*/pose/global samples to evaluate")
    if truth is None and not run.truth:
        raise RunFileError(f"{args.recording}: no sim/truth samples: give the truth with --truth MOCAP.csv")
    kinds = frozenset(k for k in args.tasks.split(",") if k) if args.tasks else None
    ev = evaluate(run, truth, tasks=kinds)
    if not ev.trials:
        raise RunFileError(f"{args.recording}: no pose has a true pose at its time (is the truth of the same run?)")
    rows = table_rows(ev)
    table = markdown(rows)
    notes = []
    if run.truncated:
        notes.append("the file was cut (its recorder was killed?): evaluated up to its last complete chunk")
    if ev.no_truth:
        notes.append(f"no truth for {', '.join(ev.no_truth)}")
    skipped = sum(ev.unscored.values())
    if skipped:
        notes.append(f"{skipped} poses outside the truth's span not scored")
    if any(run.rejected.values()):
        notes.append(f"samples failing their schema, skipped: {run.rejected}")
    print(table, end="")
    for n in notes:
        print(f"note: {n}")
    if args.out:
        from swarm.recording.eval_plots import write_plots  # matplotlib only when figures are asked for

        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ConfigError(f"--out {out} is a file: give a folder")
        out.mkdir(parents=True, exist_ok=True)
        (out / "eval.md").write_text(f"# `swarm eval {Path(args.recording).name}`\n\n{table}\n"
                                     + "".join(f"- {n}\n" for n in notes))
        (out / "eval.csv").write_text(csv_text(rows))
        for path in write_plots(ev, out, truth if truth is not None else run.truth):
            print(f"wrote {path}")
