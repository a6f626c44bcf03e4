"""Fault-recovery benchmark: recovery times for each fault, poses lost during
each, and the cost of security.

Starts its own ``swarm up`` on a free loopback port (``--robots`` simulated robots, the observer) and
injects each fault ``--runs`` times (default 3), polling conditions with deadlines:

- ``robot SIGKILL``: time to the supervisor's restart (a new pid in ``host/{host}/status``) and to
  the robot's global pose served fresh again (``swarm/state`` age < 0.5 s, captured after the kill);
  the robot's global poses lost (its normal rate over the outage minus those received);
- ``navigator SIGKILL``: kill to the state whole again (every robot alive, age < 0.5 s), and the
  restarted navigator's first answer to whole (target: 1 s); poses lost, all robots;
- ``observer SIGKILL``: kill to every robot tracked again (``observer/o1/track/*`` captured after it);
- ``router SIGKILL`` (under load: the swarm's own traffic): kill to listening again, listening to every
  robot's global pose received again (target: 1 s), kill to back; poses lost, all robots;
- ``robot SIGSTOP``: stop to frozen in ``host/{host}/status`` (lease 3 s, then 1 s), SIGCONT to fresh
  again; poses lost of that robot;
- ``link cut`` (root and ``ip netns`` only, else skipped saying why): two ``swarm up FILE --host``
  rooms in network namespaces joined by a veth pair; cut to far robots lost (near ones fresh),
  restore to back; far robots' poses lost;
- ``security``: a router and two clients from a rendered deployment, security off and mtls with ACL
  (``swarm certs``), both up at once, measured in alternating rounds: one-way latency of 64 B puts at
  about 1 kHz (median, p95) and throughput of 64 B puts (``CongestionControl.BLOCK``, every sample
  counted); mtls printed as a ratio to off.

Each fault's baseline is the pose rate measured just before it (what "lost" is counted against).
Restarts wait for the supervisor's backoff (1, 2, 4 s for the same daemon's 1st, 2nd, 3rd exit
within a minute): kill-to-back times include it, the other figures do not. Robots are rotated.

    .venv/bin/python -m bench.chaos [--runs 3] [--robots 4] [--quick] [--json]   (or: python bench/chaos)

Modules, one per concept: ``common`` (constants, progress), ``swarm_up`` (the swarm up under test and
what it serves), ``faults`` (the five process faults), ``linkcut`` (network namespaces),
``security`` (the cost of mTLS and access control), ``report`` (the table), ``__main__`` (the CLI).
"""
