"""The page's HTTP server (observer.web.server) on loopback around a fake ``handle``: every request
reaches it as a Request, PageErrors become JSON with their status and are reported, an oversized
body is refused unread, a streamed response is sent part by part. No zenoh, no observer."""

from __future__ import annotations

import json
import socket
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator

import pytest

from observer.web.errors import ConflictError, NotFoundError, PageError, RequestError
from observer.web.server import HttpServer, Request, Response, json_response, parse_http_address
from swarm.core.errors import ConfigError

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


def call(server: HttpServer, path: str, body: bytes | None = None) -> tuple[int, bytes]:
    req = urllib.request.Request(server.url + path.lstrip("/"), data=body, method="GET" if body is None else "POST",
                                 headers={"Content-Type": "application/json"})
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
        s.sendall(b"POST /echo HTTP/1.1\r\nHost: x\r\nContent-Length: many\r\n\r\n")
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
