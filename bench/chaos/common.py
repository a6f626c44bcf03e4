"""What every part of the chaos bench shares: keys, thresholds, progress lines, the errors it catches."""

from __future__ import annotations

import sys
import time

from swarm.core.errors import BenchError, WaitTimeout
from swarm.core.keys import Keys

KEYS = Keys()
FRESH_S = 0.5  # a pose younger than this in swarm/state is "fresh"
MAX_RUNS = 4  # the supervisor leaves a daemon down after 5 exits in 60 s (a crash loop)
POLL = 0.02  # s between polls of a condition: the resolution of the recovery times
FAILED = (BenchError, WaitTimeout)  # a step of the bench that failed: reported, the others still run


def say(msg: str) -> None:
    print(f"[chaos {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)
