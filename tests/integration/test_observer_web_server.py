"""The page's HTTP server (observer.web.server) on loopback around a fake ``handle``: every request
reaches it as a Request, PageErrors become JSON with their status and are reported, an oversized
body is refused unread, a streamed response is sent part by part. No zenoh, no observer."""

from __future__ import annotations

import datetime as dt
import json
import socket
import ssl
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from observer.web.auth import PageAuth
from observer.web.errors import ConflictError, NotFoundError, PageError, RequestError
from observer.web.server import HttpServer, Request, Response, json_response, parse_http_address, tls_context
from swarm.core.errors import ConfigError
from swarm.core.testing import swarm_cli, wait_until
from swarm.deploy.certs import issue, make_ca

TIMEOUT = 5.0


class FakeApp:
    def __init__(self) -> None:
        self.requests: list[Request] = []
        self.refused: list[tuple[str, PageError]] = []
        self.stream_closed = threading.Event()

    def handle(self, request: Request) -> Response:
        self.requests.append(request)
        if request.path == "/echo":
            return json_response({"method": request.method, "body": request.body.decode(),
                                  "type": request.headers["content-type"]})
        if request.path == "/stream":
            return Response(content_type="text/plain", stream=self._chunks())
        if request.path == "/busy":
            raise ConflictError("robot r1 is not tracked")
        if request.path == "/bad":
            raise RequestError("kind must be stop or resume,\n got 'dance'")
        if request.path == "/bug":
            raise ZeroDivisionError("a bug in a handler")
        raise NotFoundError(f"no such page {request.path}")

    def _chunks(self) -> Iterator[bytes]:
        try:
            yield b"one;"
            yield b"two;"
        finally:
            self.stream_closed.set()

    def on_refused(self, request: Request, exc: PageError) -> None:
        self.refused.append((request.path, exc))


@pytest.fixture
def served() -> Iterator[tuple[HttpServer, FakeApp]]:
    app = FakeApp()
    server = HttpServer(handle=app.handle, on_refused=app.on_refused, host="127.0.0.1", port=0, max_body=1024)
    server.start()
    try:
        yield server, app
    finally:
        server.close()


def call(server: HttpServer, path: str, body: bytes | None = None, **headers: str) -> tuple[int, bytes]:
    """``headers``: extra request headers, ``_`` for ``-`` in their names (Content_Type=...)."""
    sent = {"Content-Type": "application/json", **{k.replace("_", "-"): v for k, v in headers.items()}}
    req = urllib.request.Request(server.url + path.lstrip("/"), data=body, method="GET" if body is None else "POST",
                                 headers=sent)
    try:
        with urllib.request.urlopen(req, timeout=TIMEOUT) as res:
            return res.status, bytes(res.read())
    except urllib.error.HTTPError as exc:
        return exc.code, bytes(exc.read())


def test_requests_reach_handle_and_refusals_become_json(served: tuple[HttpServer, FakeApp]) -> None:
    server, app = served
    assert server.port != 0
    status, body = call(server, "/echo?x=1", b'{"a": 1}')
    assert status == 200 and json.loads(body) == {"method": "POST", "body": '{"a": 1}', "type": "application/json"}
    assert app.requests[-1].path == "/echo" and app.requests[-1].client == "127.0.0.1"
    for path, code in (("/busy", 409), ("/bad", 400), ("/nowhere", 404)):
        status, body = call(server, path)
        doc = json.loads(body)
        assert status == code and doc["ok"] is False and "\n" not in doc["error"], (path, doc)
    assert [p for p, _ in app.refused] == ["/busy", "/bad", "/nowhere"]


def test_an_oversized_body_is_refused_unread(served: tuple[HttpServer, FakeApp]) -> None:
    server, app = served
    status, body = call(server, "/echo", b"x" * 2048)
    assert status == 400 and "at most 1 KiB" in json.loads(body)["error"]
    assert not app.requests and isinstance(app.refused[-1][1], RequestError)
    with socket.create_connection(("127.0.0.1", server.port), timeout=TIMEOUT) as s:
        s.sendall(f"POST /echo HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nContent-Type: application/json\r\n"
                  "Content-Length: many\r\n\r\n".encode())
        assert s.recv(4096).startswith(b"HTTP/1.1 400")


def test_a_stream_is_sent_as_it_comes(served: tuple[HttpServer, FakeApp]) -> None:
    server, app = served
    with urllib.request.urlopen(server.url + "stream", timeout=TIMEOUT) as res:
        assert res.headers["Content-Type"] == "text/plain" and res.headers["Connection"] == "close"
        assert res.read() == b"one;two;"
    assert app.stream_closed.wait(TIMEOUT)


def test_a_taken_port_is_a_config_error(served: tuple[HttpServer, FakeApp]) -> None:
    server, _ = served
    other = HttpServer(handle=lambda r: Response(), host="127.0.0.1", port=server.port)
    with pytest.raises(ConfigError, match="cannot listen"):
        other.start()


def test_http_address() -> None:
    assert parse_http_address("8080") == ("127.0.0.1", 8080)
    assert parse_http_address("[::1]:0") == ("::1", 0)
    with pytest.raises(ConfigError):
        parse_http_address("host:99999")


def raw(port: int, request: bytes) -> bytes:
    """One raw request's answer, as a non-browser tool would send it (its headers as given)."""
    with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT) as s:
        s.sendall(request)
        out = b""
        while not out.endswith(b"}") and (chunk := s.recv(4096)):
            out += chunk
        return out


def test_a_foreign_host_is_refused_before_any_handler(served: tuple[HttpServer, FakeApp]) -> None:
    """DNS rebinding: a foreign name pointed at this machine still says its own name in Host."""
    server, app = served
    for host in ("evil.example", f"evil.example:{server.port}", f"127.0.0.1:{server.port + 1}", "", "a b"):
        answer = raw(server.port, f"GET /echo HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
        assert answer.startswith(b"HTTP/1.1 403"), (host, answer[:80])
    answer = raw(server.port, b"GET /echo HTTP/1.1\r\n\r\n")  # no Host at all
    assert answer.startswith(b"HTTP/1.1 403")
    assert not app.requests and len(app.refused) == 6
    for host in (f"127.0.0.1:{server.port}", f"localhost:{server.port}", f"LOCALHOST:{server.port}"):
        assert raw(server.port, f"GET /nowhere HTTP/1.1\r\nHost: {host}\r\n\r\n".encode()).startswith(
            b"HTTP/1.1 404"), host


def test_a_foreign_origin_and_a_non_json_post_are_refused(served: tuple[HttpServer, FakeApp]) -> None:
    """Cross-site request forgery: what a foreign page can make a browser send never reaches a handler."""
    server, app = served
    for origin in ("http://evil.example", f"http://evil.example:{server.port}", "null",
                   f"http://127.0.0.1:{server.port + 1}", f"ftp://127.0.0.1:{server.port}"):
        status, body = call(server, "/echo", b'{"a": 1}', Origin=origin)
        assert status == 403 and "refused" in json.loads(body)["error"], origin
    status, _ = call(server, "/echo", b'{"a": 1}', Sec_Fetch_Site="cross-site")
    assert status == 403
    for kind in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"):
        status, body = call(server, "/echo", b'{"a": 1}', Content_Type=kind)
        assert status == 415 and "application/json" in json.loads(body)["error"], kind
    assert not app.requests
    status, _ = call(server, "/echo", b'{"a": 1}', Origin=f"http://127.0.0.1:{server.port}",
                     Sec_Fetch_Site="same-origin", Content_Type="application/json; charset=utf-8")
    assert status == 200 and len(app.requests) == 1


def test_a_handler_bug_is_one_line_500_and_the_server_goes_on(served: tuple[HttpServer, FakeApp]) -> None:
    server, _ = served
    status, body = call(server, "/bug")
    assert status == 500 and json.loads(body) == {"ok": False, "error": "internal error (ZeroDivisionError)"}
    assert call(server, "/echo", b"{}")[0] == 200


def test_half_open_connections_are_bounded_and_timed_out() -> None:
    """Connections that never finish their request hold no more than ``per_client`` threads, the
    next ones are answered 503 at once, and each is closed after ``timeout_s``."""
    app = FakeApp()
    server = HttpServer(handle=app.handle, host="127.0.0.1", port=0, timeout_s=1.0, max_connections=8, per_client=4)
    server.start()
    threads_before = threading.active_count()
    opened: list[socket.socket] = []
    try:
        for i in range(10):
            s = socket.create_connection(("127.0.0.1", server.port), timeout=TIMEOUT)
            s.sendall(b"GET /echo HTTP/1.1\r\nHost: 127.0")  # never finished
            opened.append(s)
            if i < 4:
                wait_until(lambda: server.open_connections == len(opened), TIMEOUT, f"connection {i} served")
            else:
                assert s.recv(4096).startswith(b"HTTP/1.1 503"), i
        assert server.busy_refused == 6 and server.open_connections == 4
        assert threading.active_count() <= threads_before + 4
        for s in opened[:4]:  # the server closes each after its time-out: recv sees the end
            assert s.recv(4096) == b""
        wait_until(lambda: server.open_connections == 0, TIMEOUT, "every timed-out connection's thread gone")
        assert call(server, "/echo", b"{}")[0] == 200
    finally:
        for s in opened:
            s.close()
        server.close()


def test_with_a_token_every_request_needs_a_session() -> None:
    """A page with a login: without a session the page redirects to /login and the rest answers
    401; a wrong token is refused; the right one gives an HttpOnly, SameSite=Strict cookie that
    opens everything until logged out."""
    app = FakeApp()
    token = "a-long-enough-page-token"
    server = HttpServer(handle=app.handle, host="127.0.0.1", port=0, auth=PageAuth(token=token),
                        login_page=b"<form>login</form>")
    server.start()
    opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(), NoRedirect())
    url = server.url

    def go(path: str, body: bytes | None = None) -> tuple[int, bytes, Any]:
        req = urllib.request.Request(url + path.lstrip("/"), data=body, method="GET" if body is None else "POST",
                                     headers={"Content-Type": "application/json"})
        try:
            with opener.open(req, timeout=TIMEOUT) as res:
                return res.status, bytes(res.read()), res.headers
        except urllib.error.HTTPError as exc:
            return exc.code, bytes(exc.read()), exc.headers

    try:
        status, _, headers = go("/")
        assert status == 303 and headers["Location"] == "/login"
        assert go("/login")[:2] == (200, b"<form>login</form>")
        for path, body in (("/echo", None), ("/echo", b"{}"), ("/stream", None)):
            status, answer, _ = go(path, body)
            assert status == 401 and "log in first" in json.loads(answer)["error"], path
        assert not app.requests
        status, answer, _ = go("/login", b'{"token": "guess"}')
        assert status == 401 and json.loads(answer)["error"] == "wrong token"
        status, _, headers = go("/login", json.dumps({"token": token}).encode())
        assert status == 200 and "HttpOnly" in headers["Set-Cookie"] and "SameSite=Strict" in headers["Set-Cookie"]
        assert go("/echo", b'{"a": 2}')[0] == 200 and len(app.requests) == 1
        assert go("/logout", b"{}")[0] == 200
        assert go("/echo", b"{}")[0] == 401
    finally:
        server.close()


class NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *args: Any, **kwargs: Any) -> None:
        return None


def test_a_page_beyond_loopback_needs_a_token(tmp_path: Path) -> None:
    result = swarm_cli("observer", "run", "--id", "o1", "--keys", "k.yaml", "--homography", "h.yaml",
                       "--http", "0.0.0.0:0")
    assert result.returncode == 1 and result.stderr.strip().splitlines() == [
        "ConfigError: --http 0.0.0.0:0: a page beyond loopback commands robots and shows the arena to whoever "
        "reaches it: give it a login with --http-token-file FILE"]
    loose = tmp_path / "token"
    loose.write_text("a-long-enough-page-token\n")
    loose.chmod(0o644)
    result = swarm_cli("observer", "run", "--id", "o1", "--keys", "k.yaml", "--homography", "h.yaml",
                       "--http", "0.0.0.0:0", "--http-token-file", str(loose))
    assert result.returncode == 1 and "open to others" in result.stderr


def test_https_with_a_certificate_of_the_labs_ca(tmp_path: Path) -> None:
    """With a certificate the page is HTTPS: a client that trusts the lab's CA gets its answers (and
    a Secure session cookie); a plain-HTTP client gets no answer, counted, and the server goes on."""
    now = dt.datetime.now(dt.timezone.utc)
    ca = make_ca("test lab", now=now)
    leaf = issue(ca, "observer-o1", names=["127.0.0.1"], now=now)
    (tmp_path / "o1.pem").write_bytes(leaf.cert_pem)
    (tmp_path / "o1.key").write_bytes(leaf.key_pem)
    (tmp_path / "ca.pem").write_bytes(ca.cert_pem)
    app = FakeApp()
    server = HttpServer(handle=app.handle, on_refused=app.on_refused, port=0, auth=PageAuth(token="t" * 20),
                        tls=tls_context(tmp_path / "o1.pem", tmp_path / "o1.key"))
    server.start()
    try:
        assert server.url.startswith("https://127.0.0.1:")
        trust = ssl.create_default_context(cafile=str(tmp_path / "ca.pem"))
        req = urllib.request.Request(server.url + "login", data=json.dumps({"token": "t" * 20}).encode(),
                                     headers={"Content-Type": "application/json"}, method="POST")
        with urllib.request.urlopen(req, timeout=TIMEOUT, context=trust) as r:
            cookie = r.headers["Set-Cookie"]
        assert "Secure" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
        with pytest.raises(OSError):  # plain HTTP on the HTTPS port: no answer
            urllib.request.urlopen(f"http://127.0.0.1:{server.port}/echo", timeout=TIMEOUT)
        with pytest.raises(OSError):  # a client that does not trust the lab's CA
            urllib.request.urlopen(server.url + "login", timeout=TIMEOUT, context=ssl.create_default_context())
        wait_until(lambda: server.tls_refused >= 2, TIMEOUT, "the failed handshakes counted")
        bearer = urllib.request.Request(server.url + "nothing-here", headers={"Authorization": "Bearer " + "t" * 20})
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(bearer, timeout=TIMEOUT, context=trust)
        assert err.value.code == 404  # still serving, through the login, to the handler
        err.value.close()
    finally:
        server.close()


def test_a_certificate_that_cannot_be_used_is_one_clear_error(tmp_path: Path) -> None:
    (tmp_path / "bad.pem").write_text("not a certificate")
    with pytest.raises(ConfigError, match=r"--http-cert .*bad\.pem.*cannot use them"):
        tls_context(tmp_path / "bad.pem", tmp_path / "bad.pem")
