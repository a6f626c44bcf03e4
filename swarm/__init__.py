"""Shared core of the swarm runtime: keys, messages, geometry, config, zenoh sessions, the `swarm` command.

Layout (one concept per module):

- ``errors``      the one error hierarchy
- ``keys``        zenoh key expressions, built and parsed in one place
- ``messages``    typed message schemas, msgpack encode/decode and validation
- ``geometry``    SE(2) poses and frame transforms
- ``kinematics``  differential-drive model (shared by the robot and the simulator)
- ``camera``      camera_info files and the upward camera's projection model
- ``beacon``      the beacon's geometry
- ``config``      config layering: defaults, file, flags, KEY=VALUE overrides
- ``session``     the one zenoh session factory and its command-line flags
- ``runtime``     daemon lifecycle: signals, liveliness, clean shutdown
- ``sim``         the simulated world (robots' hardware, rendered camera frames)
- ``cli``         the ``swarm`` command
"""

__version__ = "0.1.0"
