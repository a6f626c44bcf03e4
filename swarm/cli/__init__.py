"""The ``swarm`` command: one subcommand per daemon or tool (``swarm --help``)."""
