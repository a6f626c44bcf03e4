"""The one error hierarchy of the runtime: every error it raises on purpose is one of these.

    SwarmError                  anything the runtime raises on purpose
    ├── ConfigError             a bad config file, flag or KEY=VALUE override
    │   ├── CameraFileError     an unreadable or invalid camera_info YAML
    │   └── DeploymentError     an invalid deployment file (names the file and the field's path)
    ├── KeyExprError            a key that is not one of docs/keys-and-messages.md's keys
    ├── SchemaError             a message that fails validation (names key, field, value)
    ├── FieldError              swarm.core.fields: a value that fails its field's declaration; its
    │                           callers raise it as theirs (ConfigError, DeploymentError, SchemaError)
    ├── SitesError              a sites map or image that place recognition cannot use
    ├── ConnectError            no zenoh router/peer reachable
    ├── NoReply                 a query (`swarm get`) that nothing answered
    ├── ImageError              images a command cannot use
    │   ├── UnreadableImages    `swarm locate`: an image OpenCV cannot read
    │   └── CalibrationError    `swarm calibrate`: unreadable, mixed sizes, too few boards found
    ├── SupervisionError        `swarm up`: a child that did not start or stop cleanly
    ├── VizError                geometry or style a robot cannot show (invalid WKT, bad colour)
    ├── ProtocolError           a motor-controller message that cannot be encoded
    ├── CommandRefused          a robot command that cannot be carried out now (not localized, ...)
    ├── AckError                a command no robot acknowledged in time, or that it refused
    ├── PageError               the observer's page: a request it could not serve (HTTP 500)
    │   ├── RequestError        a malformed or invalid body (400); counted as bad input
    │   ├── NotFoundError       no such page or action (404)
    │   ├── UnauthorizedError   no session: the page needs a login with its token (401)
    │   ├── ForbiddenError      a request from a foreign site: its Host or Origin is not the page's (403)
    │   ├── MediaTypeError      a POST body that does not say it is JSON (415)
    │   ├── BusyError           too many connections open, from that client or in all (503)
    │   ├── UnansweredError     a command the robot did not acknowledge within 1 s (504)
    │   └── ConflictError       well-formed, but the robot is not tracked or has no heading yet (409)
    ├── WaitTimeout             swarm.core.testing: a condition not met before its deadline (tests, benches)
    ├── BenchError              a benchmark (bench/) that cannot set up what it measures
    └── RunFileError            a recorded run that cannot be read (missing, empty, not MCAP) or evaluated

Entry points catch ``SwarmError`` and print ``TypeName: message`` on one line, exit 1
(``swarm.core.runtime.run_main``). Messages say the cause and, where there is one, the fix.
"""

from __future__ import annotations

from http import HTTPStatus
from typing import Any


class SwarmError(Exception):
    """Base of every error the runtime raises on purpose."""


class ConfigError(SwarmError):
    """A config file, flag or override is invalid; the message names it and says what is allowed."""


class CameraFileError(ConfigError):
    """A camera_info YAML cannot be read or is invalid."""


class DeploymentError(ConfigError):
    """A deployment file is invalid; the message names the file and the field's path."""


class KeyExprError(SwarmError):
    """A key expression does not match any key of the contract (docs/keys-and-messages.md)."""


class SitesError(SwarmError):
    """A sites map (``swarm sites``) is missing, empty, corrupt or of another image size, or an image
    cannot be used with it; the message names the file or site and what is expected."""


class ConnectError(SwarmError):
    """Zenoh could not open a session (no router or peer reachable)."""


class NoReply(SwarmError):
    """A query got no reply (nothing serves the key, or every answer was an error)."""


class ImageError(SwarmError):
    """Images a command cannot use."""


class UnreadableImages(ImageError):
    """``swarm locate``: one or more images cannot be read."""


class CalibrationError(ImageError):
    """The images do not allow a calibration (unreadable, mixed sizes, too few boards found)."""


class SupervisionError(SwarmError):
    """``swarm up``: a supervised child did not start, or did not exit cleanly."""


class VizError(SwarmError):
    """Geometry or style that cannot be shown (invalid WKT, a bad colour, ...)."""


class ProtocolError(SwarmError):
    """A motor-controller message cannot be encoded (a value out of its wire range)."""


class CommandRefused(SwarmError):
    """A robot command that cannot be carried out now; the message says why (not localized, no beacon pose)."""


class AckError(SwarmError):
    """A command the robot did not acknowledge in time (not running, unreachable, not allowed), or refused."""


class WaitTimeout(SwarmError):
    """A condition was not met before its deadline (``swarm.core.testing.wait_until``)."""


class BenchError(SwarmError):
    """A benchmark cannot set up what it measures (a daemon exited, a command failed)."""


class SchemaError(SwarmError):
    """A message failed validation.

    Attributes name where: the zenoh ``key`` it came on, the ``field`` (dotted path, or
    ``<payload>`` for the whole message), the offending ``value`` and the ``reason``.
    """

    def __init__(self, key: str, field: str, value: Any, reason: str) -> None:
        self.key = key
        self.field = field
        self.value = value
        self.reason = reason
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        # the one format of validation errors (swarm.core.fields.Problem): SOURCE: PATH: REASON, got VALUE
        super().__init__(f"{key}: {field}: {reason}, got {shown}")


class FieldError(SwarmError):
    """A value that fails its field's declaration (swarm.core.fields); ``problem`` names the field's
    path, the value and the reason. The engine's callers turn it into their own error, naming the
    source: ConfigError, DeploymentError, SchemaError."""

    def __init__(self, problem: Any) -> None:
        super().__init__(problem.message("<value>"))
        self.problem = problem


class PageError(SwarmError):
    """A request the observer's page cannot serve; ``status`` is its HTTP status, the message one line
    (the reason the JSON answer {ok: false, error} gives)."""

    status = HTTPStatus.INTERNAL_SERVER_ERROR

    def __init__(self, reason: object) -> None:
        super().__init__(" ".join(str(reason).split()))  # one line, whatever the cause's text held


class RequestError(PageError):
    """An HTTP body that is not what the action takes: the message says what was wrong and what is allowed."""

    status = HTTPStatus.BAD_REQUEST


class NotFoundError(PageError):
    """No such page or action."""

    status = HTTPStatus.NOT_FOUND


class UnauthorizedError(PageError):
    """A request without a live session where the page needs a login, or a wrong token."""

    status = HTTPStatus.UNAUTHORIZED


class ForbiddenError(PageError):
    """A request another site made a browser send: a Host (DNS rebinding) or an Origin (cross-site
    request forgery) that is not the page's own."""

    status = HTTPStatus.FORBIDDEN


class MediaTypeError(PageError):
    """A POST whose body is not declared ``application/json`` (a form or text/plain body, which a
    foreign page can send without asking)."""

    status = HTTPStatus.UNSUPPORTED_MEDIA_TYPE


class BusyError(PageError):
    """More connections open than the page serves at once (from one client, or in all)."""

    status = HTTPStatus.SERVICE_UNAVAILABLE


class UnansweredError(PageError):
    """A command sent that the robot did not acknowledge in time (not running, unreachable, not allowed)."""

    status = HTTPStatus.GATEWAY_TIMEOUT


class ConflictError(PageError):
    """A valid request the observer's state cannot serve now (the robot is not tracked, has no heading)."""

    status = HTTPStatus.CONFLICT


class RunFileError(SwarmError):
    """A recorded run (``swarm replay``, ``swarm eval``) that cannot be read: missing, empty, not MCAP,
    or with nothing to evaluate."""
