"""Passwords of a deployment's principals (security mode ``password``).

The passwords file is a YAML map ``principal: password`` (``robot-r1: ...``), kept apart from the
deployment file so that the deployment can be shared. Pure: ``parse_passwords`` validates a loaded
map, ``generate_passwords`` makes one; reading and writing is the CLI's.
"""

from __future__ import annotations

import secrets
from collections.abc import Iterable
from typing import Any

from swarm.core.errors import DeploymentError


def parse_passwords(doc: Any, source: str, principals: Iterable[str]) -> dict[str, str]:
    """principal -> password; DeploymentError naming a missing principal or a bad password."""
    if not isinstance(doc, dict):
        raise DeploymentError(f"{source}: a passwords file is a YAML map principal: password")
    out: dict[str, str] = {}
    for name in principals:
        if name not in doc:
            raise DeploymentError(f"{source}: {name}: missing (every principal of the deployment needs a password; "
                                  "`swarm deploy passwords FILE` writes them all)")
        value = doc[name]
        if not isinstance(value, str) or len(value) < 8 or any(c in value for c in ":\n\r"):
            raise DeploymentError(f"{source}: {name}: a password is a string of 8 characters or more, without "
                                  "':' or line breaks")
        out[name] = value
    return out


def generate_passwords(principals: Iterable[str], existing: dict[str, str] | None = None) -> dict[str, str]:
    """A random password (128 bits, URL-safe) for each principal not in ``existing``."""
    out = dict(existing or {})
    for name in principals:
        out.setdefault(name, secrets.token_urlsafe(16))
    return out
