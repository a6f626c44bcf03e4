"""The simulated world: the robots' hardware when there is no hardware.

- ``world``   robots' differential-drive kinematics in an arena, motor watchdog (pure)
- ``render``  the upward camera's frame from a robot's true pose: ceiling, beacon, noise (pure)
- ``daemon``  ``swarm sim``: the world's clock, frames, encoders and truth on zenoh
"""
