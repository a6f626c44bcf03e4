"""How ``swarm up`` watches its children, with or without a deployment file: the host's status on
zenoh (``swarm.core.host_status``), restarts until stopped, and the shutdown in waves."""

from __future__ import annotations

import threading
from pathlib import Path

import zenoh

from swarm.core.errors import SupervisionError
from swarm.core.host_status import HostReporter
from swarm.core.keys import Keys
from swarm.core.session import ZenohOptions, open_session
from swarm.core.supervisor import Supervisor


class HostReport:
    """The supervisor's HostReporter with the zenoh session it owns."""

    def __init__(self, session: zenoh.Session, reporter: HostReporter) -> None:
        self.session, self.reporter = session, reporter

    def poll(self) -> None:
        self.reporter.poll()

    def close(self) -> None:
        self.reporter.close()
        self.session.close()


def report_on_zenoh(sup: Supervisor, zopts: ZenohOptions, host_id: str) -> HostReport:
    """``host/{host}/status`` and frozen-child detection for ``sup`` (see swarm.core.host_status)."""
    session = open_session(zopts, "supervisor")
    reporter = HostReporter(session=session, keys=Keys(zopts.prefix), supervisor=sup, host=host_id)
    reporter.start()
    return HostReport(session, reporter)


def supervise(sup: Supervisor, reporter: HostReport | None, stop: threading.Event) -> None:
    """Restart what exits and report frozen children until ``stop``."""
    while not stop.wait(0.2):
        sup.poll()
        if reporter is not None:
            reporter.poll()


def shut_down(sup: Supervisor, reporter: HostReport | None, log_dir: Path) -> None:
    """Stop every child in waves (routers last); SupervisionError if one did not exit cleanly."""
    print("swarm up: stopping", flush=True)
    if reporter is not None:
        reporter.close()
    clean = sup.stop_all()
    print("swarm up: stopped" if clean else "swarm up: stopped, but not every daemon exited cleanly", flush=True)
    if not clean:
        raise SupervisionError(f"some daemons did not exit cleanly on shutdown (logs: {log_dir})")
