"""`swarm eval` as a user runs it, on runs written by the recorder's own writer: the tables, the
CSV, the figures, a cut file, a motion-capture truth, and bad input (one line, exit 1)."""

from __future__ import annotations

import math
from pathlib import Path

from swarm.core.keys import Keys
from swarm.core.messages import MSGPACK, Beacon, PoseGlobal, TaskReport
from swarm.core.schema import encode
from swarm.core.sim_messages import Truth
from swarm.core.testing import swarm_cli
from swarm.recording.eval_plots import NAMES
from swarm.recording.run_writer import RunWriter, Sample

T0 = 1_700_000_000_000_000_000
MS = 1_000_000


def write_run(path: Path, *, truth: bool = True, poses: bool = True) -> None:
    """r1 drives a straight line twice (two tasks), served 1 cm to the side and 1 degree off."""
    with path.open("wb") as f:
        w = RunWriter(f, Keys(), chunk_bytes=8192)
        w.add(Sample("swarm/beacon/b1", encode(Beacon(t=T0, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[0.0, 0.0, 0.0])),
                     MSGPACK, T0))
        for start, end in [(0, 2000), (3000, 5000)]:
            w.add(Sample("swarm/robot/r1/task", encode(TaskReport(t=T0 + start * MS, task="trajectory")), MSGPACK,
                         T0 + start * MS))
            for ms in range(start, end, 50):
                t = T0 + ms * MS
                x = 0.1 * (ms - start) / 1000
                if truth:
                    w.add(Sample("swarm/sim/truth/r1", encode(Truth(t=t, x=x, y=0.0, theta=0.0)), MSGPACK, t))
                if poses and ms % 100 == 0:
                    w.add(Sample("swarm/robot/r1/pose/global", encode(PoseGlobal(
                        t=t, x=x, y=0.01, theta=math.radians(1.0), beacon="b1")), MSGPACK, t + 5 * MS))
            w.add(Sample("swarm/robot/r1/task", encode(TaskReport(t=T0 + end * MS, task="trajectory", state="done")),
                         MSGPACK, T0 + end * MS))
        w.close()


def test_eval_prints_the_papers_table_and_writes_csv_and_figures(tmp_path: Path) -> None:
    run = tmp_path / "run.mcap"
    write_run(run)
    done = swarm_cli("eval", str(run), "--out", str(tmp_path / "eval"), timeout=60)
    assert done.returncode == 0, done.stderr
    assert "| r1 | 1 | trajectory done | 20 | 1.00 | 0.00 |" in done.stdout
    assert "| r1 | 2 | trajectory done | 20 | 1.00 |" in done.stdout
    for name in ("eval.md", "eval.csv", *NAMES):
        assert (tmp_path / "eval" / name).stat().st_size > 0, name
    rows = (tmp_path / "eval" / "eval.csv").read_text().splitlines()
    assert rows[0].split(",")[:5] == ["robot", "trial", "task", "n", "pos_mean_cm"]
    last = dict(zip(rows[0].split(","), rows[-1].split(",")))
    assert last["robot"] == "all" and last["n"] == "40"
    assert abs(float(last["pos_mean_cm"]) - 1.0) < 1e-6 and abs(float(last["ang_mean_deg"]) - 1.0) < 1e-6


def test_eval_of_a_cut_file_says_so(tmp_path: Path) -> None:
    run = tmp_path / "run.mcap"
    write_run(run)
    data = run.read_bytes()
    run.write_bytes(data[: len(data) * 2 // 3])
    done = swarm_cli("eval", str(run), timeout=60)
    assert done.returncode == 0, done.stderr
    assert "note: the file was cut" in done.stdout


def test_eval_against_motion_capture(tmp_path: Path) -> None:
    run = tmp_path / "run.mcap"
    write_run(run, truth=False)
    mocap = tmp_path / "mocap.csv"
    mocap.write_text("t,id,x,y,theta\n" + "".join(
        f"{(T0 + ms * MS) / 1e9:.3f},r1,{0.1 * (ms % 3000 if ms >= 3000 else ms) / 1000},0.03,0.0\n"
        for ms in range(0, 5000, 20)))
    done = swarm_cli("eval", str(run), "--truth", str(mocap), timeout=60)
    assert done.returncode == 0, done.stderr
    assert "| **all** | **all** |" in done.stdout and "| 2.00 |" in done.stdout  # 2 cm off mocap's y


def test_eval_bad_input(tmp_path: Path) -> None:
    no_truth = tmp_path / "no-truth.mcap"
    write_run(no_truth, truth=False)
    no_poses = tmp_path / "no-poses.mcap"
    write_run(no_poses, poses=False)
    (tmp_path / "text.mcap").write_text("hello")
    (tmp_path / "bad.csv").write_text("when,who\n1,r1\n")
    for args, why in [([str(no_truth)], "no sim/truth"), ([str(no_poses)], "no robot/*/pose/global"),
                      ([str(tmp_path / "text.mcap")], "not an MCAP file"),
                      ([str(no_truth), "--truth", str(tmp_path / "bad.csv")], "needs the header")]:
        done = swarm_cli("eval", *args, timeout=60)
        assert done.returncode == 1, (args, done.stdout, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and why in lines[0], done.stderr
