"""The page's HTTP server: requests in, responses out, nothing of the observer in it.

    server = HttpServer(handle=app.handle, on_refused=app.refused, host="127.0.0.1", port=0, log=log)
    server.start()          # serves on a thread; server.port is the port bound (port 0: a free one)
    server.close()

``handle(Request) -> Response`` is the only way in: every request, GET or POST, goes through
``Handler._serve``, which is also where a check on every request (authentication, an Origin check)
belongs. A ``PageError`` raised while reading or handling a request becomes the JSON answer
{ok: false, error} with its status, and is reported to ``on_refused``.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from email.message import Message
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from observer.web.errors import PageError, RequestError
from swarm.core.errors import ConfigError

MAX_BODY = 64 * 1024


@dataclass(frozen=True)
class Request:
    method: str  # GET or POST
    path: str  # without the query string
    headers: Message = field(default_factory=Message)  # names case-insensitive: headers["origin"]
    body: bytes = b""
    client: str = ""  # the peer's address


@dataclass(frozen=True)
class Response:
    """A whole body, or a ``stream`` of chunks sent as they come (the connection closes after it)."""

    status: int = HTTPStatus.OK
    body: bytes = b""
    content_type: str = "application/json"
    stream: Iterator[bytes] | None = field(default=None, compare=False)


def json_response(doc: Mapping[str, Any], status: int = HTTPStatus.OK) -> Response:
    return Response(status=status, body=json.dumps(doc, separators=(",", ":")).encode())


def error_response(exc: PageError) -> Response:
    return json_response({"ok": False, "error": str(exc)}, exc.status)


def parse_http_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` (host 127.0.0.1: loopback by default) for ``--http``; ConfigError if malformed."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = "127.0.0.1", text
    host = host.strip("[]") or "127.0.0.1"
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ConfigError(f"--http {text!r}: expected HOST:PORT, for example 127.0.0.1:8080")
    return host, int(port)


class HttpServer:
    """A threading HTTP/1.1 server around one ``handle`` function (see the module docstring)."""

    def __init__(self, *, handle: Callable[[Request], Response], host: str = "127.0.0.1", port: int = 8080,
                 on_refused: Callable[[Request, PageError], None] | None = None,
                 log: logging.Logger | None = None, max_body: int = MAX_BODY) -> None:
        self.handle = handle
        self.on_refused = on_refused
        self.host = host
        self._port = port
        self.log = log or logging.getLogger("observer.web.http")
        self.max_body = max_body
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port served (the one bound when started with port 0)."""
        return int(self._server.server_address[1]) if self._server is not None else self._port

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def start(self) -> None:
        """Bind and serve on a daemon thread; ConfigError if the address cannot be listened on."""
        try:
            server = ThreadingHTTPServer((self.host, self._port), _handler_class(self))
        except OSError as exc:
            raise ConfigError(f"--http {self.host}:{self._port}: cannot listen ({exc.strerror})") from None
        server.daemon_threads = True
        self._server = server
        self._thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="observer-web", daemon=True)
        self._thread.start()

    def close(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
        if self._thread is not None:
            self._thread.join(2.0)


def _handler_class(server: HttpServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "swarm-observer"
        protocol_version = "HTTP/1.1"

        def log_message(self, format: str, *args: Any) -> None:
            server.log.debug("http %s " + format, self.address_string(), *args)

        def do_GET(self) -> None:
            self._serve()

        def do_POST(self) -> None:
            self._serve()

        def _serve(self) -> None:
            request = Request(method=self.command, path=self.path.split("?", 1)[0], headers=self.headers,
                              client=self.client_address[0])
            try:
                request = self._with_body(request)
                # the one place every request passes: a check on all of them (authentication, Origin) goes here
                response = server.handle(request)
            except PageError as exc:
                if server.on_refused is not None:
                    server.on_refused(request, exc)
                response = error_response(exc)
            if response.stream is None:
                self._send(response)
            else:
                self._send_stream(response, response.stream)

        def _with_body(self, request: Request) -> Request:
            if request.method != "POST":
                return request
            try:
                length = int(self.headers.get("Content-Length", "0"))
            except ValueError:
                length = -1
            if not 0 <= length <= server.max_body:
                self.close_connection = True  # the body was not read: the connection cannot be reused
                raise RequestError(f"a JSON body of at most {server.max_body // 1024} KiB")
            return replace(request, body=self.rfile.read(length))

        def _send(self, response: Response) -> None:
            self.send_response(response.status)
            self.send_header("Content-Type", response.content_type)
            self.send_header("Content-Length", str(len(response.body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(response.body)

        def _send_stream(self, response: Response, stream: Iterator[bytes]) -> None:
            self.send_response(response.status)
            self.send_header("Content-Type", response.content_type)
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            self.end_headers()
            self.close_connection = True
            try:
                for chunk in stream:
                    self.wfile.write(chunk)
                    self.wfile.flush()
            except (BrokenPipeError, ConnectionResetError, TimeoutError):
                return  # the viewer went away
            finally:
                close = getattr(stream, "close", None)  # a generator's: its finally runs now
                if close is not None:
                    close()

    return Handler
