"""The swarm runtime, in three layers (``docs/architecture.md``; ``lint-imports`` checks them):

- ``swarm.core``: the shared core (keys, messages, geometry, camera model, config, errors, sessions);
- the roles, beside this package: ``robot``, ``navigator``, ``observer`` (each imports only the core);
- the applications on top: ``swarm.sim`` (the simulated world), ``swarm.deploy`` (a lab's
  deployment), ``swarm.cli`` (the ``swarm`` command).
"""

__version__ = "0.1.0"
