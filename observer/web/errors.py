"""What the page asked for and cannot have: each error carries its HTTP status, and its message is
the one-line reason the JSON answer {ok: false, error} gives.

    SwarmError (swarm.errors)
    └── PageError           500: the request was fine, the observer could not do it (saving H failed)
        ├── RequestError    400: a malformed or invalid body; counted as bad input
        ├── NotFoundError   404: no such page or action
        └── ConflictError   409: well-formed, but the robot is not tracked or has no heading yet
"""

from __future__ import annotations

from http import HTTPStatus

from swarm.errors import SwarmError


class PageError(SwarmError):
    """A request the page cannot serve; ``status`` is the HTTP status, the message one line."""

    status = HTTPStatus.INTERNAL_SERVER_ERROR

    def __init__(self, reason: object) -> None:
        super().__init__(" ".join(str(reason).split()))  # one line, whatever the cause's text held


class RequestError(PageError):
    """An HTTP body that is not what the action takes: the message says what was wrong and what is allowed."""

    status = HTTPStatus.BAD_REQUEST


class NotFoundError(PageError):
    status = HTTPStatus.NOT_FOUND


class ConflictError(PageError):
    """A valid request the observer's state cannot serve now (the robot is not tracked, has no heading)."""

    status = HTTPStatus.CONFLICT
