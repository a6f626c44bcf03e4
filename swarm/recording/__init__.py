"""Runs recorded to MCAP and played back: ``swarm record``, ``swarm replay`` (docs/recording.md)."""
