"""The observer's web page: the augmented video live, class toggles, and commands to robots.

    web = ObserverWeb(session=session, keys=keys, observer_id="o1", H_image_to_world=H, port=8080)
    web.start()                          # subscribes to robots' viz/symbol/log, serves HTTP
    web.on_frame(frame_bgr, reports)     # after each observer step: draws the overlay, keeps the JPEG
    web.close()

HTTP (loopback by default; ``port=0`` picks a free port, see ``web.port``):

- ``GET /``: the page: ``static/index.html``, with ``GET /app.css`` and ``GET /app.js`` (package data).
- ``GET /stream.mjpg``: multipart/x-mixed-replace JPEG stream of the augmented frames.
- ``GET /frame.jpg``: the latest augmented frame.
- ``GET /state.json``: {robots: [{id, u, v, x, y, theta, t, log: [...]}], classes: {name: {visible,
  color, alpha}}, width, height, frames, bad_input, H}.
- ``POST /classes`` {layer, visible?, color?, alpha?}: change a class (takes effect next frame).
- ``POST /command`` {id, kind: "stop" | "resume"}: publish a Command on ``robot/{id}/cmd``.
- ``POST /waypoint`` {id, u, v}: the pixel goes to the world through H, then into the robot's own
  frame through its tracked pose and heading; a Command waypoint (frame "robot") is published and
  the answer is the acknowledgement {ok, x, y, frame}.
- ``POST /calibrate`` {points: [{u, v, x, y}, ...]}: H_image_to_world from N >= 4 clicked pixels
  and the world points (m) the user typed for them; used at once (tracks and identities carry
  over) and saved to the observer's homography file (the previous one kept as ``FILE.bak``).
  Answer: {ok, points, rms_m, max_m, rms_px, H, saved}.
- ``POST /adjust`` {origin: {u, v}, direction?: {u, v}}: the paper's click-and-drag adjustment: the
  clicked floor point becomes the world origin and the drag direction the world +x axis (a rigid
  change of the world frame). Answer and saving as for /calibrate.

Each MJPEG part carries ``X-Frame-Time`` (capture time of the frame, ns since the epoch) so a
client can measure the page's end-to-end video delay (bench/page_delay.py).

Errors are JSON {ok: false, error} with a one-line reason and status 400 (a bad body: counted as bad
input), 404 (unknown path), 409 (the robot is not tracked, or has no heading yet) or 500 (a
calibration in use could not be saved); ``observer.web.errors`` draws the tree.

Modules: ``app`` (ObserverWeb: poses, H, routing, applying actions), ``actions`` (bodies parsed into
typed actions, pure), ``server`` (the HTTP server around one ``handle`` function), ``mjpeg`` (the
latest JPEG and the stream), ``cache`` (the zenoh side: robots' viz, symbols and logs; commands),
``assets`` and ``static/`` (the page's HTML, CSS and JavaScript).
"""

from observer.web.app import ObserverWeb
from observer.web.errors import ConflictError, NotFoundError, PageError, RequestError
from observer.web.mjpeg import read_mjpeg_part
from observer.web.server import parse_http_address

__all__ = ["ConflictError", "NotFoundError", "ObserverWeb", "PageError", "RequestError", "parse_http_address",
           "read_mjpeg_part"]
