"""The observer: a fixed camera over the arena that identifies robots by their LED blink codes and
tracks them; ``observer.overlay`` draws on its frames and ``observer.daemon`` runs it live.

The offline core is pure (arrays and times in, reports out); import from its modules:

- ``observer.observer``   ``Observer(codes=, H_image_to_world=, colours=, params=)``: ``process(frame, t)``
                          -> ``TrackReport`` list, ``feed_odometry(id, t, theta, w)``, ``stats()``
- ``observer.spots``      bright spots of a frame: threshold and components, coarse to fine, mean colour
- ``observer.colours``    blue/green logistic regression on (B, G), its default and its file
- ``observer.blink``      blink codes of LEDs on their own clocks: blue shares, switch times, runs
                          matched to codes (agree, slip, conflict) at each LED's own rate
- ``observer.tracker``    candidate and identified tracks, one online loop (``IdentityTracker.step``) over:
  ``track_state``         the per-track arrays and lost robots; ``tracker_params`` its tuning
  ``association``         Kalman-gated, colour-aware optimal assignment; close encounters
  ``runs``                each track's switches and runs, what its code predicts, its colour levels
  ``naming``              identification by runs, re-identification of lost robots
  ``verification``        continuous re-verification of every identity against its blink code
- ``observer.heading``    heading from the instant velocity vector fused with odometry
- ``observer.blink_codes`` the robots' blink codes: the keys file (conventions.md), a generator of
                          one-slip-distinct codes
- ``observer.homography`` the H_image_to_world file, calibration from points, origin/direction adjustment
- ``observer.evaluate``   quality against ground truth (simulated clips)
- ``observer.overlay``    the augmented view, one pass per kind of thing (``overlay_style``: classes and
                          colours; ``overlay_canvas``: the OpenCV primitives)
- ``observer.web``        the live page: HTTP server, typed actions, MJPEG, the robots' zenoh cache
- ``observer.cli``        ``swarm observer calibrate | calibrate-colors | keys | run``

``swarm observe VIDEO`` (swarm/cli/observe.py) runs it over a video file; the simulated overhead
camera is ``swarm.sim.overhead``. The offline core imports no zenoh: the live daemon and the page
(``observer.web``) adapt it.
"""
