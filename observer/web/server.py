"""The page's HTTP server: requests in, responses out, nothing of the observer in it.

    server = HttpServer(handle=app.handle, on_refused=app.refused, host="127.0.0.1", port=0, log=log)
    server.start()          # serves on a thread; server.port is the port bound (port 0: a free one)
    server.close()

``handle(Request) -> Response`` is the only way in: every request, GET or POST, goes through
``Handler._serve``, which first asks the ``RequestGuard`` (``observer.web.guard``) whether the
request is the page's own site's: a foreign Host or Origin, or a POST body not declared JSON, is
refused there. A ``PageError`` raised while reading, checking or handling a request becomes the
JSON answer {ok: false, error} with its status, and is reported to ``on_refused``; any other
exception is logged and answered 500 in one line (the connection always gets an answer).

Bounded: a connection idle or stalled for ``timeout_s`` (half-sent requests, a viewer that stopped
reading) is closed; at most ``max_connections`` are open at once, ``per_client`` from one address;
the next are answered 503 at once and closed, so half-open connections cannot pile up threads.

HTTPS with ``tls`` (an ``ssl.SSLContext``, ``tls_context(cert, key)``): each connection's TLS
handshake runs on its own thread under the same time-out, a failed one is counted
(``tls_refused``) and closed; the session cookie is then ``Secure``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import socket
import ssl
import threading
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from email.message import Message
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from observer.web.actions import parse_body
from observer.web.auth import PageAuth, set_cookie
from observer.web.errors import BusyError, PageError, RequestError, UnauthorizedError
from observer.web.guard import RequestGuard
from swarm.core.errors import ConfigError

MAX_BODY = 64 * 1024
TIMEOUT_S = 10.0  # a connection idle or stalled this long is closed
MAX_CONNECTIONS = 64  # open at once, in all
PER_CLIENT = 16  # open at once from one address (the page itself uses 3: the stream, state polls, a POST)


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
    headers: tuple[tuple[str, str], ...] = ()  # more headers (Set-Cookie, Location)


def json_response(doc: Mapping[str, Any], status: int = HTTPStatus.OK) -> Response:
    return Response(status=status, body=json.dumps(doc, separators=(",", ":")).encode())


def error_response(exc: PageError) -> Response:
    return json_response({"ok": False, "error": str(exc)}, exc.status)


def tls_context(cert: str | Path, key: str | Path) -> ssl.SSLContext:
    """A server TLS context (TLS 1.2 or later) from a PEM certificate and its key; ConfigError if unusable."""
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.minimum_version = ssl.TLSVersion.TLSv1_2
    try:
        ctx.load_cert_chain(str(cert), str(key))
    except (OSError, ssl.SSLError) as exc:
        raise ConfigError(f"--http-cert {cert} / --http-key {key}: cannot use them ({exc})") from None
    return ctx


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
                 log: logging.Logger | None = None, max_body: int = MAX_BODY, names: Iterable[str] = (),
                 timeout_s: float = TIMEOUT_S, max_connections: int = MAX_CONNECTIONS,
                 per_client: int = PER_CLIENT, auth: PageAuth | None = None, login_page: bytes = b"",
                 tls: ssl.SSLContext | None = None) -> None:
        self.handle = handle
        self.tls = tls  # None: plain HTTP (loopback, or a trusted network)
        self.tls_refused = 0  # connections whose TLS handshake failed
        self.on_refused = on_refused
        self.host = host
        self._port = port
        self.log = log or logging.getLogger("observer.web.http")
        self.max_body = max_body
        self.names = tuple(names)  # what else the page is known by (its device's DNS names), for the Host check
        self.timeout_s = timeout_s
        self.max_connections = max_connections
        self.per_client = per_client
        self.guard = RequestGuard.serving(port, self.names)
        self.auth = auth  # None: no login (loopback only); else every request but /login needs a session
        self.login_page = login_page
        self.busy_refused = 0  # connections answered 503 because too many were open
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port served (the one bound when started with port 0)."""
        return int(self._server.server_address[1]) if self._server is not None else self._port

    @property
    def open_connections(self) -> int:
        """Connections being served now (each on a thread of its own)."""
        return self._server.open_connections if isinstance(self._server, _BoundedServer) else 0

    @property
    def url(self) -> str:
        return f"{'https' if self.tls is not None else 'http'}://{self.host}:{self.port}/"

    def start(self) -> None:
        """Bind and serve on a daemon thread; ConfigError if the address cannot be listened on."""
        try:
            server = _BoundedServer((self.host, self._port), _handler_class(self), self)
        except OSError as exc:
            raise ConfigError(f"--http {self.host}:{self._port}: cannot listen ({exc.strerror})") from None
        self._server = server
        self.guard = RequestGuard.serving(self.port, self.names)  # the port bound (port 0: a free one)
        self._thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="observer-web", daemon=True)
        self._thread.start()

    def close(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
        if self._thread is not None:
            self._thread.join(2.0)


class _BoundedServer(ThreadingHTTPServer):
    """A thread per connection, up to the page's limits; beyond them a 503 at once."""

    daemon_threads = True
    request_queue_size = 128  # the listen backlog: a burst of connects is accepted, then answered or refused

    def __init__(self, address: tuple[str, int], handler: type[BaseHTTPRequestHandler], page: HttpServer) -> None:
        self.page = page
        self._open: Counter[str] = Counter()
        self._lock = threading.Lock()
        super().__init__(address, handler)

    def process_request(self, request: Any, client_address: Any) -> None:
        client = str(client_address[0])
        with self._lock:
            full = (sum(self._open.values()) >= self.page.max_connections
                    or self._open[client] >= self.page.per_client)
            if not full:
                self._open[client] += 1
        if full and self.page.tls is not None:  # no answer a TLS client could read before its handshake
            self.page.busy_refused += 1
            with contextlib.suppress(OSError):
                request.close()
            return
        if full:
            self.page.busy_refused += 1
            busy = error_response(BusyError(f"too many connections open (at most {self.page.per_client} "
                                            f"from one client, {self.page.max_connections} in all)"))
            head = (f"HTTP/1.1 {busy.status} Service Unavailable\r\nContent-Type: application/json\r\n"
                    f"Content-Length: {len(busy.body)}\r\nConnection: close\r\n\r\n").encode()
            _answer_and_close(request, head + busy.body)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self._release(client)
            raise

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            if self.page.tls is not None:
                request.settimeout(self.page.timeout_s)  # a handshake that stalls frees its thread
                request = self.page.tls.wrap_socket(request, server_side=True, do_handshake_on_connect=False)
                try:
                    request.do_handshake()
                except (ssl.SSLError, OSError):
                    self.page.tls_refused += 1
                    with contextlib.suppress(OSError):
                        request.close()
                    return
            super().process_request_thread(request, client_address)
        finally:
            self._release(str(client_address[0]))

    @property
    def open_connections(self) -> int:
        with self._lock:
            return sum(self._open.values())

    def _release(self, client: str) -> None:
        with self._lock:
            self._open[client] -= 1
            if self._open[client] <= 0:
                del self._open[client]


def _answer_and_close(sock: socket.socket, data: bytes) -> None:
    """Send ``data`` and close: what the client had sent is read first (a socket closed with unread
    bytes resets the connection, and the client may never see the answer)."""
    try:
        sock.settimeout(1.0)
        sock.sendall(data)
        sock.shutdown(socket.SHUT_WR)
        sock.settimeout(0.1)  # what is still on its way (a few packets), not a client that sends on
        for _ in range(16):
            if not sock.recv(65536):
                break
    except OSError:
        pass
    finally:
        sock.close()


def _handler_class(server: HttpServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "swarm-observer"
        protocol_version = "HTTP/1.1"
        timeout = server.timeout_s  # the socket's: a half-sent request or a stalled viewer frees its thread
        # headers and body go out as two writes: without TCP_NODELAY the body waits for the client's
        # delayed ACK, 40 ms per answer on a kept-alive connection (bench/page_login.py: 23 requests/s)
        disable_nagle_algorithm = True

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
                server.guard.check(request.method, self.headers, self._local_address())
                request = self._with_body(request)
                response = self._logged_in(request) if server.auth is not None else server.handle(request)
            except PageError as exc:
                if server.on_refused is not None:
                    server.on_refused(request, exc)
                response = error_response(exc)
            except Exception as exc:  # a bug, not a refusal: logged whole, answered in one line
                server.log.exception("http %s %s failed", request.method, request.path)
                response = json_response({"ok": False, "error": f"internal error ({type(exc).__name__})"},
                                         HTTPStatus.INTERNAL_SERVER_ERROR)
                self.close_connection = True
            if response.stream is None:
                self._send(response)
            else:
                self._send_stream(response, response.stream)

        def _logged_in(self, request: Request) -> Response:
            """The login and logout, or the request's answer if it carries a live session."""
            auth = server.auth
            assert auth is not None
            if request.path == "/login":
                if request.method == "GET":
                    return Response(body=server.login_page, content_type="text/html; charset=utf-8")
                token = parse_body(request.body).get("token")
                sid = auth.login(token, request.client)
                server.log.info("page: a session opened for %s", request.client)
                cookie = set_cookie(sid, auth.ttl_s, secure=server.tls is not None)
                return Response(body=b'{"ok":true}', headers=(("Set-Cookie", cookie),))
            if not (auth.valid(request.headers.get("Cookie"))
                    or auth.bearer(request.headers.get("Authorization"), request.client)):
                if request.method == "GET" and request.path in ("/", "/index.html"):
                    return Response(status=HTTPStatus.SEE_OTHER, headers=(("Location", "/login"),))
                raise UnauthorizedError("log in first (/login, with the page's token)")
            if request.path == "/logout" and request.method == "POST":
                auth.logout(request.headers.get("Cookie"))
                return Response(body=b'{"ok":true}', headers=(("Set-Cookie", set_cookie("", 0)),))
            return server.handle(request)

        def _local_address(self) -> str:
            try:
                return str(self.connection.getsockname()[0])
            except OSError:
                return ""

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
            try:
                body = self.rfile.read(length)
            except TimeoutError:
                self.close_connection = True
                raise RequestError(f"the body did not arrive within {server.timeout_s:g} s") from None
            return replace(request, body=body)

        def _send(self, response: Response) -> None:
            self.send_response(response.status)
            self.send_header("Content-Type", response.content_type)
            self.send_header("Content-Length", str(len(response.body)))
            self.send_header("Cache-Control", "no-store")
            for name, value in response.headers:
                self.send_header(name, value)
            self.end_headers()
            try:
                self.wfile.write(response.body)
            except (BrokenPipeError, ConnectionResetError, TimeoutError):
                self.close_connection = True  # the client went away before its answer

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
