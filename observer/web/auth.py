"""Who may use the page: a login with the page's secret token, then a session cookie. Pure apart
from the clock and the random session ids it is given.

    auth = PageAuth(token=read_token_file("page.token"))
    sid = auth.login(attempt, client="10.0.0.7")      # a new session id, or a PageError
    auth.valid(request.headers.get("Cookie"))         # True for a live session's cookie

The token is the page's password: at least 16 characters, kept in a file only its owner may read
(``read_token_file`` refuses a file others can read). A login compares it in constant time and
opens a session: a random id in a cookie that is ``HttpOnly`` (no script reads it) and
``SameSite=Strict`` (no other site's page sends it), valid ``ttl_s`` (12 h) and at most
``max_sessions`` at once (the oldest goes). Five wrong tokens from one address within a minute
lock that address out for a minute. A script sends the token itself on every request instead
(``Authorization: Bearer TOKEN``), under the same lockout.
"""

from __future__ import annotations

import hmac
import os
import secrets
import stat
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from http.cookies import CookieError, SimpleCookie
from pathlib import Path

from observer.web.errors import UnauthorizedError
from swarm.core.errors import ConfigError

COOKIE = "swarm_page"
MIN_TOKEN = 16


def read_token_file(path: str | Path) -> str:
    """The page's token from ``path`` (its first line); ConfigError if unreadable, too short, or
    readable by anyone but its owner."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
        text = p.read_text().strip().splitlines()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the page's token file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: the page's token file is not text") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(f"{p}: the page's token file is open to others (mode {stat.S_IMODE(mode):o}): chmod 600 it")
    token = text[0].strip() if text else ""
    if len(token) < MIN_TOKEN:
        raise ConfigError(f"{p}: the page's token must be at least {MIN_TOKEN} characters")
    return token


def write_token_file(path: str | Path) -> str:
    """A new random token written to ``path`` (created, mode 0600, never over an existing file)."""
    token = secrets.token_urlsafe(24)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(token + "\n")
    return token


def ensure_token_file(path: str | Path) -> str:
    """The page's token from ``path``; a new random one written there first if there is no file."""
    if not Path(path).exists():
        try:
            return write_token_file(path)
        except FileExistsError:
            pass  # made meanwhile by another process: read it
        except OSError as exc:
            raise ConfigError(f"{path}: cannot make the page's token file ({exc.strerror})") from None
    return read_token_file(path)


@dataclass
class PageAuth:
    """Sessions opened by logging in with ``token`` (see the module docstring)."""

    token: str
    ttl_s: float = 12 * 3600.0
    max_sessions: int = 64
    max_failures: int = 5  # wrong tokens from one address ...
    failure_window_s: float = 60.0  # ... within this long lock it out for as long
    clock: Callable[[], float] = time.monotonic
    new_id: Callable[[], str] = field(default=lambda: secrets.token_urlsafe(32))
    _sessions: OrderedDict[str, float] = field(default_factory=OrderedDict, init=False)
    _failures: dict[str, deque[float]] = field(default_factory=dict, init=False)

    def login(self, attempt: object, client: str) -> str:
        """A new session id for the right token; UnauthorizedError for a wrong one or a locked-out client."""
        now = self.clock()
        self._check(attempt, client, now)
        self._expire(now)
        while len(self._sessions) >= self.max_sessions:
            self._sessions.popitem(last=False)
        sid = self.new_id()
        self._sessions[sid] = now + self.ttl_s
        return sid

    def bearer(self, authorization: str | None, client: str) -> bool:
        """Does this Authorization header carry the token (``Bearer TOKEN``: a script's login, with no
        cookie)? A wrong token counts towards the client's lockout like a wrong login."""
        if not authorization or not authorization.startswith("Bearer "):
            return False
        try:
            self._check(authorization[len("Bearer "):].strip(), client, self.clock())
        except UnauthorizedError:
            return False
        return True  # no session: the header comes with every request

    def _check(self, attempt: object, client: str, now: float) -> None:
        """UnauthorizedError unless ``attempt`` is the token and ``client`` is not locked out."""
        recent = self._failures.setdefault(client, deque())
        while recent and now - recent[0] > self.failure_window_s:
            recent.popleft()
        if len(recent) >= self.max_failures:
            raise UnauthorizedError(f"too many wrong tokens from {client}: try again in a minute")
        if not (isinstance(attempt, str) and hmac.compare_digest(attempt.encode(), self.token.encode())):
            recent.append(now)
            raise UnauthorizedError("wrong token")
        if not recent:
            self._failures.pop(client, None)

    def valid(self, cookie_header: str | None) -> bool:
        """Does this Cookie header carry a live session?"""
        sid = session_of(cookie_header)
        if sid is None:
            return False
        until = self._sessions.get(sid)
        if until is None:
            return False
        if self.clock() > until:
            del self._sessions[sid]
            return False
        return True

    def logout(self, cookie_header: str | None) -> None:
        sid = session_of(cookie_header)
        if sid is not None:
            self._sessions.pop(sid, None)

    def _expire(self, now: float) -> None:
        for sid in [s for s, until in self._sessions.items() if now > until]:
            del self._sessions[sid]


def session_of(cookie_header: str | None) -> str | None:
    """The session id in a Cookie header, or None."""
    if not cookie_header:
        return None
    jar: SimpleCookie = SimpleCookie()
    try:
        jar.load(cookie_header)
    except CookieError:
        return None
    morsel = jar.get(COOKIE)
    return morsel.value if morsel is not None and morsel.value else None


def set_cookie(sid: str, ttl_s: float, secure: bool = False) -> str:
    """The Set-Cookie header's value for session ``sid``."""
    return (f"{COOKIE}={sid}; Max-Age={int(ttl_s)}; Path=/; HttpOnly; SameSite=Strict"
            + ("; Secure" if secure else ""))
