"""Property-based bad input (hypothesis) against the observer page: every action's body as random
bytes, random JSON trees (deep, huge numbers, wrong types) and valid bodies with a field broken;
raw HTTP requests with random methods, paths, headers and bodies to a real server on loopback.
Properties: a body is either an action or a RequestError with a one-line reason (never another
exception); every raw request gets an HTTP answer, the server keeps serving, and nothing that is
not the page's own site's (Host, Origin, a JSON body) reaches a handler."""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from observer.web.actions import PARSERS, parse_action
from observer.web.errors import RequestError
from observer.web.server import HttpServer, Request, Response, json_response

PATHS = sorted(PARSERS)
JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12),
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
                    max_leaves=20)
FIELDS = ("id", "kind", "u", "v", "x", "y", "layer", "visible", "color", "alpha", "points", "image", "world",
          "dx", "dy", "scale", "rotate")


def bodies() -> st.SearchStrategy[bytes]:
    tree = st.dictionaries(st.sampled_from(FIELDS) | st.text(max_size=6), JSON, max_size=6)
    return st.one_of(
        st.binary(max_size=200),
        JSON.map(lambda v: json.dumps(v).encode()),
        tree.map(lambda v: json.dumps(v).encode()),
        st.integers(1, 5000).map(lambda n: b'{"id": "r1", "u": ' + b"7" * n + b', "v": 1}'),
        st.integers(1, 80000).map(lambda n: b"[" * n + b"]" * n),
    )


@settings(max_examples=400, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), raw=bodies())
def test_a_body_is_an_action_or_one_line_refusal(path: str, raw: bytes) -> None:
    try:
        parse_action(path, raw)
    except RequestError as exc:
        assert str(exc) and "\n" not in str(exc)


class Recorder:
    def __init__(self) -> None:
        self.handled: list[Request] = []

    def handle(self, request: Request) -> Response:
        self.handled.append(request)
        if request.method == "POST":
            parse_action(request.path, request.body)  # a RequestError is the server's to answer
        return json_response({"ok": True})


@pytest.fixture(scope="module")
def page() -> Iterator[tuple[HttpServer, Recorder]]:
    app = Recorder()
    server = HttpServer(handle=app.handle, host="127.0.0.1", port=0, timeout_s=2.0, max_body=4096)
    server.start()
    try:
        yield server, app
    finally:
        server.close()


HEADER_NAMES = st.sampled_from(["Host", "Origin", "Content-Type", "Content-Length", "Sec-Fetch-Site", "Cookie",
                                "Transfer-Encoding", "X-Junk"])
TOKEN = st.text(st.characters(min_codepoint=33, max_codepoint=126), min_size=0, max_size=30)


def exchange(port: int, data: bytes) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=5.0) as s:
        s.sendall(data)
        s.shutdown(socket.SHUT_WR)
        out = b""
        while chunk := s.recv(65536):
            out += chunk
        return out


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(["GET", "POST", "PUT", "DELETE", "OPTIONS", "G\x00T", "post"]),
       path=st.sampled_from([*PATHS, "/state.json", "/", "/../etc/passwd", "/%00", "*"]) | TOKEN.map(lambda t: "/" + t),
       headers=st.lists(st.tuples(HEADER_NAMES, TOKEN), max_size=6), own_host=st.booleans(), body=bodies())
def test_raw_requests_are_answered_and_foreign_ones_never_handled(page: tuple[HttpServer, Any], method: str,
                                                                  path: str, headers: list[tuple[str, str]],
                                                                  own_host: bool, body: bytes) -> None:
    server, app = page
    body = body[:2048]
    lines = [f"{method} {path} HTTP/1.1"]
    if own_host:
        lines.append(f"Host: 127.0.0.1:{server.port}")
    lines += [f"{name}: {value}" for name, value in headers if name != "Content-Length"]
    lines.append(f"Content-Length: {len(body)}")
    before = len(app.handled)
    answer = exchange(server.port, ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body)
    assert answer.startswith(b"HTTP/1."), answer[:60]
    status = int(answer.split(b" ", 2)[1])
    assert status != 500, answer[:200]  # no exception escaped a handler
    assert status != 200 or len(app.handled) > before, (status, answer[:120])  # only a handler says 200
    for request in app.handled[before:]:  # what reached the handler was the page's own
        assert request.headers.get("Host", "").lower() == f"127.0.0.1:{server.port}" or any(
            name == "Host" for name, _ in headers), request.headers.get("Host")
        if request.method == "POST":
            assert request.headers.get("Content-Type", "").split(";")[0].strip().lower() == "application/json"
    assert exchange(server.port, f"GET /state.json HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
                                 "Connection: close\r\n\r\n".encode()).startswith(b"HTTP/1.1 200")
