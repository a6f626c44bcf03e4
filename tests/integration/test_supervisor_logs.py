"""The supervisor's log pump against a disk that takes nothing: a real child writing far more than
a pipe holds into a log that is /dev/full. Before, the pump died on the first write error, the pipe
filled and the child blocked in its next print, alive to zenoh and hung."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from swarm.core.supervisor import ChildSpec, Supervisor
from swarm.core.testing import wait_until

LINES = 100_000  # about 1.2 MB: twenty times what a pipe holds
CHILD = f"for i in range({LINES}): print('line', i)\nprint('done')"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_a_full_disk_drops_and_counts_lines_and_the_child_runs_on(tmp_path: Path) -> None:
    sup = Supervisor([ChildSpec("robot r1", [sys.executable, "-c", CHILD])], log_dir=tmp_path, console=None)
    child = sup.children[0]
    child.log_path.symlink_to("/dev/full")  # every write to the log fails: ENOSPC
    sup.start(child)
    try:
        wait_until(lambda: child.proc is not None and child.proc.poll() is not None, 30.0,
                   "the child to finish printing (not blocked on a full pipe)")
        assert child.proc is not None and child.proc.returncode == 0
        assert child.reader is not None
        child.reader.join(10.0)
        assert not child.reader.is_alive()
        assert child.log_dropped == LINES + 1
        said = (tmp_path / "supervisor.log").read_text()
        assert "robot r1: its log" in said and "cannot be written (No space left on device)" in said
        assert said.count("cannot be written") == 1  # said once, not per line
    finally:
        sup.stop_all()


def test_a_log_that_works_keeps_every_line(tmp_path: Path) -> None:
    sup = Supervisor([ChildSpec("robot r1", [sys.executable, "-c", CHILD])], log_dir=tmp_path, console=None)
    child = sup.children[0]
    sup.start(child)
    try:
        wait_until(lambda: child.proc is not None and child.proc.poll() is not None, 30.0, "the child to finish")
        assert child.reader is not None
        child.reader.join(10.0)
        lines = child.log_path.read_text().splitlines()
        assert len(lines) == LINES + 1 and lines[-1] == "done" and child.log_dropped == 0
    finally:
        sup.stop_all()
