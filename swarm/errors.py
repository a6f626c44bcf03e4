"""The one error hierarchy of the runtime.

    SwarmError                  anything the runtime raises on purpose
    ├── ConfigError             a bad config file, flag or KEY=VALUE override
    │   └── CameraFileError     an unreadable or invalid camera_info YAML
    ├── KeyExprError            a key that is not one of contract.md's keys
    ├── SchemaError             a message that fails validation (names key, field, value)
    ├── SitesError              a sites map or image that place recognition cannot use
    └── ConnectError            no zenoh router/peer reachable

Entry points catch ``SwarmError`` and print ``TypeName: message`` on one line, exit 1.
"""

from __future__ import annotations

from typing import Any


class SwarmError(Exception):
    """Base of every error the runtime raises on purpose."""


class ConfigError(SwarmError):
    """A config file, flag or override is invalid; the message names it and says what is allowed."""


class CameraFileError(ConfigError):
    """A camera_info YAML cannot be read or is invalid."""


class KeyExprError(SwarmError):
    """A key expression does not match any key of the contract."""


class SitesError(SwarmError):
    """A sites map (``swarm sites``) is missing, empty, corrupt or of another image size, or an image
    cannot be used with it; the message names the file or site and what is expected."""


class ConnectError(SwarmError):
    """Zenoh could not open a session (no router or peer reachable)."""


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
        super().__init__(f"{key}: field {field!r} = {shown}: {reason}")
