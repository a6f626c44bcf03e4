"""The robot: beacon localization from its upward camera, odometry, driving, and its daemon.

- ``blobs``            bright-disk detection in one frame (pure: array in, blobs out)
- ``beacon_locator``   blobs -> N, J, Q -> verified triangle -> pose in the beacon frame (pure)
- ``odometry``         wheel-encoder odometry with exact arc integration (pure)
- ``estimator``        last beacon fix composed with odometry since (pure)
- ``behaviour``        what the robot does when nobody commands it (pure)
- ``hardware``         the ports a camera and a motor controller implement
- ``sim_hardware``     those ports on the simulator's zenoh keys (an adapter)
- ``daemon``           the robot daemon: I/O at the edge, ``step()`` and ``run()``
- ``cli``              ``swarm robot``
"""
