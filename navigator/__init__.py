"""The navigator: announces the beacon it projects, converts robots' beacon-frame poses to the
global frame, and serves the swarm's state.

- ``swarm_state``  the table of robots' latest global poses, liveness and ages (pure)
- ``config``       the navigator's configuration
- ``daemon``       zenoh I/O: subscriptions, publications, the ``state`` queryable
- ``cli``          ``swarm navigator``
"""
