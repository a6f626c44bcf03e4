"""The shared core, the lowest layer: what every role and application needs, and nothing of theirs.

It imports no role (``robot``, ``navigator``, ``observer``) and no application (``swarm.sim``,
``swarm.deploy``, ``swarm.cli``); ``pyproject.toml``'s import contracts check it (``lint-imports``).
One concept per module:

- ``errors``       the one error hierarchy
- ``keys``         zenoh key expressions, built and parsed in one place
- ``schema``       the message field declarations, msgpack encode/decode and validation
- ``messages``     the typed messages of the contract
- ``geometry``     SE(2) poses and frame transforms
- ``kinematics``   the differential-drive model (shared by the robot and the simulator)
- ``camera``       camera_info files and the upward camera's projection model (``data/``: the reference camera)
- ``beacon``       the beacon's geometry
- ``coverage``     where a beacon of a given size is seen from: the area a navigator serves
- ``config``       config layering: defaults, file, flags, KEY=VALUE overrides
- ``session``      the one zenoh session factory and its command-line flags
- ``runtime``      daemon lifecycle: signals, logging, publishers, bad input counted
- ``daemon``       the one daemon shell (declared entities, status, liveliness) and ``run_daemon``
- ``supervisor``   child processes: start, watch, stop in order
- ``host_status``  a host's status queryable (its daemons, load)
- ``mailbox``      the latest value, handed between threads
- ``testing``      what tests and benches share: deadlines, free ports, processes, sample recorders
"""
