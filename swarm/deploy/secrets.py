"""Passwords of a deployment's principals (security mode ``password``), and who holds which secret.

The passwords file is a YAML map ``principal: password`` (``robot-r1: ...``), kept apart from the
deployment file so that the deployment can be shared. Pure: ``parse_passwords`` validates a loaded
map, ``generate_passwords`` makes one; reading and writing is the CLI's.

A host holds only the secrets it needs (``host_secrets``): the passwords (or certificates) of the
principals that run on it, and, for each of its routers, the passwords of the principals that
connect to that router (``router_users``, its dictionary). So a stolen robot computer yields that
robot's own credentials, not the operator's. ``swarm deploy passwords FILE --host H`` writes the
part of the full file that host H needs.
"""

from __future__ import annotations

import secrets
from collections.abc import Iterable
from typing import Any

from swarm.core.errors import DeploymentError
from swarm.deploy.model import Deployment, principal


def host_principals(dep: Deployment, host: str) -> list[str]:
    """The principals that run on ``host``: its routers and the devices placed on it."""
    return ([principal("router", r.id) for r in dep.routers if r.host == host]
            + [principal(role, d.id) for role, d in dep.devices() if d.host == host])


def router_users(dep: Deployment, router_id: str) -> list[str]:
    """The principals that connect to router ``router_id``: the devices whose router it is, and the
    routers that open a link to it (its password dictionary holds these, and no others)."""
    return ([principal(role, d.id) for role, d in dep.devices() if d.router == router_id]
            + [principal("router", r.id) for r in dep.routers if router_id in r.links])


def host_secrets(dep: Deployment, host: str) -> list[str]:
    """Whose passwords ``host`` needs: its own principals, and those connecting to its routers."""
    names = host_principals(dep, host)
    for r in dep.routers:
        if r.host == host:
            names += router_users(dep, r.id)
    return list(dict.fromkeys(names))


def parse_passwords(doc: Any, source: str, principals: Iterable[str]) -> dict[str, str]:
    """principal -> password; DeploymentError naming a missing principal or a bad password."""
    if not isinstance(doc, dict):
        raise DeploymentError(f"{source}: a passwords file is a YAML map principal: password")
    out: dict[str, str] = {}
    for name in principals:
        if name not in doc:
            raise DeploymentError(f"{source}: {name}: missing (this host needs its password; "
                                  "`swarm deploy passwords FILE [--host H]` writes them)")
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
