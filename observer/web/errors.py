"""What the page asked for and cannot have: the page's errors, drawn in ``swarm.core.errors``' tree.

    SwarmError (swarm.core.errors)
    └── PageError           500: the request was fine, the observer could not do it (saving H failed)
        ├── RequestError    400: a malformed or invalid body; counted as bad input
        ├── NotFoundError   404: no such page or action
        ├── UnauthorizedError 401: no session (the page needs a login with its token), a wrong token
        ├── ForbiddenError  403: a foreign Host or Origin (DNS rebinding, cross-site forgery)
        ├── MediaTypeError  415: a POST body not declared application/json
        ├── BusyError       503: too many connections open (from that client, or in all)
        ├── UnansweredError 504: the robot did not acknowledge the command within 1 s
        └── ConflictError   409: well-formed, but the robot is not tracked or has no heading yet

Each carries its HTTP status; its message is the one-line reason the JSON answer gives.
"""

from __future__ import annotations

from swarm.core.errors import (
    BusyError,
    ConflictError,
    ForbiddenError,
    MediaTypeError,
    NotFoundError,
    PageError,
    RequestError,
    UnansweredError,
    UnauthorizedError,
)

__all__ = ["BusyError", "ConflictError", "ForbiddenError", "MediaTypeError", "NotFoundError", "PageError",
           "RequestError", "UnansweredError", "UnauthorizedError"]
