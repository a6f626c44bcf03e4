"""The page's login (observer.web.auth): the token file's rules, sessions, their expiry and bound,
and the lock-out after wrong tokens; on a fake clock."""

from __future__ import annotations

import os
from itertools import count
from pathlib import Path

import pytest

from observer.web.auth import COOKIE, PageAuth, read_token_file, session_of, set_cookie, write_token_file
from observer.web.errors import UnauthorizedError
from swarm.core.errors import ConfigError
from swarm.core.testing import FakeClock

TOKEN = "a-long-enough-page-token"


def make(clock: FakeClock, **kw: object) -> PageAuth:
    ids = count()
    return PageAuth(token=TOKEN, clock=clock, new_id=lambda: f"s{next(ids)}", **kw)  # type: ignore[arg-type]


def cookie(sid: str) -> str:
    return f"theme=dark; {COOKIE}={sid}"


def test_a_login_opens_a_session_that_ends() -> None:
    clock = FakeClock()
    auth = make(clock, ttl_s=100.0)
    sid = auth.login(TOKEN, "10.0.0.7")
    assert auth.valid(cookie(sid)) and not auth.valid(cookie("s99")) and not auth.valid(None)
    assert not auth.valid(f"{COOKIE}=") and not auth.valid("garbage;;=;")
    clock.advance(101.0)
    assert not auth.valid(cookie(sid))
    sid = auth.login(TOKEN, "10.0.0.7")
    auth.logout(cookie(sid))
    assert not auth.valid(cookie(sid))


def test_wrong_tokens_are_refused_and_lock_the_client_out() -> None:
    clock = FakeClock()
    auth = make(clock)
    for attempt in ("wrong", TOKEN[:-1], TOKEN + "x", None, 12):
        with pytest.raises(UnauthorizedError, match="wrong token"):
            auth.login(attempt, "10.0.0.9")
    with pytest.raises(UnauthorizedError, match="too many wrong tokens"):
        auth.login(TOKEN, "10.0.0.9")  # even the right one, for a minute
    assert auth.valid(cookie(auth.login(TOKEN, "10.0.0.8")))  # another client is not locked out
    clock.advance(61.0)
    assert auth.valid(cookie(auth.login(TOKEN, "10.0.0.9")))


def test_sessions_are_bounded_the_oldest_goes() -> None:
    auth = make(FakeClock(), max_sessions=3)
    sids = [auth.login(TOKEN, "10.0.0.7") for _ in range(4)]
    assert [auth.valid(cookie(s)) for s in sids] == [False, True, True, True]


def test_the_cookie_is_http_only_and_same_site_strict() -> None:
    value = set_cookie("abc", 3600)
    assert value.startswith(f"{COOKIE}=abc;") and "HttpOnly" in value and "SameSite=Strict" in value
    assert "Secure" in set_cookie("abc", 3600, secure=True)
    assert session_of(f"{COOKIE}=abc") == "abc"


def test_token_files(tmp_path: Path) -> None:
    path = tmp_path / "page.token"
    token = write_token_file(path)
    assert read_token_file(path) == token and len(token) >= 16
    assert (path.stat().st_mode & 0o777) == 0o600
    with pytest.raises(FileExistsError):
        write_token_file(path)  # never over an existing file
    os.chmod(path, 0o644)
    with pytest.raises(ConfigError, match="open to others"):
        read_token_file(path)
    short = tmp_path / "short"
    short.write_text("tiny\n")
    os.chmod(short, 0o600)
    with pytest.raises(ConfigError, match="at least 16"):
        read_token_file(short)
    with pytest.raises(ConfigError, match="cannot read"):
        read_token_file(tmp_path / "absent")


def test_a_script_sends_the_token_as_a_bearer_header_under_the_same_lockout() -> None:
    auth = make(FakeClock(), max_sessions=1)
    session = auth.login(TOKEN, "10.0.0.8")
    assert auth.bearer(f"Bearer {TOKEN}", "10.0.0.7")
    assert auth.valid(cookie(session))  # a script's requests open no session, so push out none
    for header in (None, "", TOKEN, f"Basic {TOKEN}", "Bearer wrong", "Bearer "):
        assert not auth.bearer(header, "10.0.0.9")
    for _ in range(3):
        assert not auth.bearer("Bearer still wrong", "10.0.0.9")
    assert not auth.bearer(f"Bearer {TOKEN}", "10.0.0.9")  # five wrong ones: locked out, like a login
