"""Which requests the page serves: its own site's only. Pure: a request's headers and the address
it arrived on in, a refusal (``PageError``) or nothing out.

A browser sends requests wherever a page it shows asks, and says so in two headers:

- ``Host``: the name the browser resolved. A foreign site that re-binds its own name to this
  machine's address (DNS rebinding) can then read the page's state and video as same-origin, but
  its requests still carry its own name. So the Host must be the address the connection arrived
  on (a number a foreign name cannot be), a loopback name on loopback (``localhost``), or one of
  the names the page is told it is known by (``names``: the device's DNS names).
- ``Origin`` (and ``Sec-Fetch-Site``): which site made the request. A foreign page may POST to this
  one (cross-site request forgery); the browser then names that site. When present it must be
  this page's own (scheme http or https, same host and port); a tool that sends neither (curl,
  ``swarm`` itself) is not a browser fooled by a page.

A POST must also declare its body ``application/json``: a foreign page can send a form or
text/plain body without the browser asking this server first, never JSON.
"""

from __future__ import annotations

import ipaddress
from collections.abc import Iterable
from dataclasses import dataclass, field
from email.message import Message

from observer.web.errors import ForbiddenError, MediaTypeError

LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost"})


def _split_host(value: str) -> tuple[str, int | None] | None:
    """``host[:port]`` (``[v6]:port`` too) as (lower-case host without brackets, port or None); None if malformed."""
    value = value.strip().lower()
    if not value or any(c in value for c in " /\\@?#"):
        return None
    if value.startswith("["):
        end = value.find("]")
        if end < 0:
            return None
        host, rest = value[1:end], value[end + 1:]
        if rest and not rest.startswith(":"):
            return None
        port = rest[1:] if rest else ""
    else:
        host, _, port = value.partition(":")
        if ":" in port:
            return None
    if port and not (port.isdigit() and int(port) <= 65535):
        return None
    return host.rstrip("."), int(port) if port else None


def is_loopback(host: str) -> bool:
    """Is ``host`` (a name or an address) this machine's loopback?"""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _same_address(a: str, b: str) -> bool:
    try:
        return ipaddress.ip_address(a) == ipaddress.ip_address(b)
    except ValueError:
        return False


@dataclass(frozen=True)
class RequestGuard:
    """The page's own site: its ``port`` and the extra ``names`` it is known by."""

    port: int
    names: frozenset[str] = field(default_factory=frozenset)

    @classmethod
    def serving(cls, port: int, names: Iterable[str] = ()) -> RequestGuard:
        return cls(port, frozenset(n.strip().lower().rstrip(".") for n in names if n.strip()))

    def own(self, host: str, port: int | None, local_address: str) -> bool:
        """Is ``host:port`` this page, reached on ``local_address`` (the connection's own address)?"""
        if port is not None and port != self.port:
            return False
        if host in self.names or _same_address(host, local_address):
            return True
        return is_loopback(host) and is_loopback(local_address)

    def check(self, method: str, headers: Message, local_address: str) -> None:
        """Nothing if the page serves this request; ForbiddenError or MediaTypeError saying why not."""
        raw_host = headers.get("Host")
        host = _split_host(raw_host) if raw_host is not None else None
        if host is None or not self.own(host[0], host[1] if host[1] is not None else self.port, local_address):
            raise ForbiddenError(f"Host {raw_host!r} is not this page's (a foreign name pointed here?)")
        origin = headers.get("Origin")
        if origin is not None and origin != "null":
            scheme, sep, rest = origin.partition("://")
            parsed = _split_host(rest) if sep and scheme.lower() in ("http", "https") else None
            default = 443 if scheme.lower() == "https" else 80
            if parsed is None or not self.own(parsed[0], parsed[1] if parsed[1] is not None else default,
                                              local_address):
                raise ForbiddenError(f"Origin {origin!r} is not this page: requests from other sites are refused")
        elif origin == "null":
            raise ForbiddenError("Origin 'null' (a sandboxed or local file page) is refused")
        if headers.get("Sec-Fetch-Site", "").lower() == "cross-site":
            raise ForbiddenError("a cross-site request (Sec-Fetch-Site) is refused")
        if method == "POST":
            kind = headers.get("Content-Type", "").split(";", 1)[0].strip().lower()
            if kind != "application/json":
                raise MediaTypeError(f"a POST body must be application/json, got {kind or 'none'!r}")
