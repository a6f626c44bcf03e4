"""Runs recorded to MCAP, played back, evaluated and shown live in Foxglove: ``swarm record``,
``swarm replay``, ``swarm eval``, ``swarm foxglove`` (docs/recording.md)."""
