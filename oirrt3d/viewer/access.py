"""Who may use a running viewer: same-origin pages that hold the launch's secret token.

Binding 127.0.0.1 keeps other machines out, not other web pages: any page open in the user's
browser may open a WebSocket to ``ws://127.0.0.1:PORT/``, and browsers apply no same-origin rule
to WebSockets. So every request to a viewer, the page and its WebSocket alike, passes
:meth:`AccessGuard.refusal` during the HTTP handshake, before viser sees it:

- **The token.** A random secret drawn per launch. The first request carries it in the URL
  (``/?token=...``, the address ``oirrt3d view`` prints); the answer sets it as an HttpOnly,
  ``SameSite=Strict`` cookie named for the port, which the page's WebSocket then sends. Scripts
  may send it as ``?token=`` or an ``Authorization: token ...`` header. Without it: 403. This
  keeps out other pages, other users of a shared machine and, with ``--host 0.0.0.0``, the
  network.
- **Same origin.** A request with an ``Origin`` header must come from the page the viewer serves
  (its ``Origin`` names the ``Host`` it asked for); ``Origin: null`` (a sandboxed frame) is
  refused. A missing ``Origin`` is a non-browser client, which still needs the token.
- **Host.** On a loopback bind the ``Host`` must be a loopback name (127.0.0.1, localhost,
  [::1]), so a DNS-rebound name cannot reach the viewer even before the token is checked.

viser 1.1.1 has no hook for this: it passes its own ``process_request`` to
``websockets.asyncio.server.serve`` inside its server thread. :func:`guarded_server` builds a
``ViserServer`` while a wrapper of ``serve`` is armed with the guard, and refuses to return a
server whose handshake the guard did not wrap (a viser that changed its internals fails closed,
never open). Servers are built one at a time under a lock; while one is built, a ViserServer
that other code builds in another thread would get the same guard (stricter, never looser).
"""

from __future__ import annotations

import hmac
import http
import ipaddress
import logging
import secrets
import threading
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

import websockets.asyncio.server

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")


def is_loopback(host: str) -> bool:
    """Does binding ``host`` keep the server to this machine?"""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    """A fresh secret: 32 random bytes as 43 URL-safe characters."""
    return secrets.token_urlsafe(32)


def _one(headers, name: str) -> str | None:
    """The value of a header sent at most once (None when absent or sent twice)."""
    values = headers.get_all(name)
    return values[0] if len(values) == 1 else None


def _host_name(netloc: str) -> str:
    """The host part of ``host:port`` (``[::1]:8080`` -> ``::1``)."""
    return urlsplit(f"//{netloc}").hostname or ""


class AccessGuard:
    """The handshake check of one viewer server.

    Parameters
    ----------
    token : str
        The secret every request must carry (see the module docstring).
    loopback : bool
        The server is bound to a loopback address: ``Host`` must name one.
    """

    def __init__(self, token: str, loopback: bool) -> None:
        if not token:
            raise ValueError("token: expected a non-empty secret")
        self.token, self.loopback = token, loopback
        self.installed = False
        """Set once the guard wraps a server's handshake."""

    @staticmethod
    def cookie_name(port: int) -> str:
        """The cookie that holds the token for the viewer on ``port`` (cookies ignore ports, so
        two viewers on one host need two names).
        """
        return f"oirrt3d-viewer-{port}"

    def _given(self, request, port: int) -> tuple[str | None, bool]:
        """The token the request carries (or None) and whether it came in the URL."""
        query = parse_qs(urlsplit(request.path).query).get("token")
        if query:
            return (query[0] if len(query) == 1 else None), True
        auth = _one(request.headers, "Authorization") or ""
        if auth.lower().startswith("token "):
            return auth[6:].strip(), False
        cookies = request.headers.get_all("Cookie")
        try:
            jar = SimpleCookie("; ".join(cookies))
        except CookieError:
            return None, False
        morsel = jar.get(self.cookie_name(port))
        return (morsel.value if morsel is not None else None), False

    def refusal(self, request, port: int) -> str | None:
        """Why the request is refused (None: let it through)."""
        for name in ("Host", "Origin", "Authorization"):
            if len(request.headers.get_all(name)) > 1:
                return f"more than one {name} header"
        host = _one(request.headers, "Host")
        if host is None:
            return "no Host header"
        if self.loopback and _host_name(host) not in LOOPBACK_NAMES:
            return f"Host {host!r} is not this machine's loopback address"
        origin = _one(request.headers, "Origin")
        if origin is not None:
            parts = urlsplit(origin)
            if origin == "null" or parts.scheme not in ("http", "https") or parts.netloc != host:
                return f"cross-origin request from {origin!r}"
        given, _ = self._given(request, port)
        if given is None or not hmac.compare_digest(given.encode(), self.token.encode()):
            return "missing or wrong token: open the address `oirrt3d view` printed (with its ?token=)"
        return None

    def wrap(self, inner):
        """Viser's ``process_request`` with the guard in front of it."""

        def process_request(connection, request):
            port = int(connection.local_address[1])
            why = self.refusal(request, port)
            if why is not None:
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"oirrt3d viewer: refused: {why}\n")
            response = inner(connection, request) if inner is not None else None
            given, in_url = self._given(request, port)
            if response is not None and in_url:
                response.headers["Set-Cookie"] = f"{self.cookie_name(port)}={given}; Path=/; HttpOnly; SameSite=Strict"
            return response

        self.installed = True
        return process_request


class _QuietHandshakes(logging.Filter):
    """Drop websockets' report of a connection closed before its request (browsers open spare
    sockets): viser filters it only once a request has reached it, which a refused one never does.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        return record.getMessage() != "opening handshake failed"


logging.getLogger("websockets.server").addFilter(_QuietHandshakes())

_build_lock = threading.Lock()
_armed: AccessGuard | None = None
_original_serve = websockets.asyncio.server.serve


def _serve(handler, *args, **kwargs):
    guard = _armed
    if guard is not None:
        kwargs["process_request"] = guard.wrap(kwargs.get("process_request"))
    return _original_serve(handler, *args, **kwargs)


def guarded_server(host: str, port: int, guard: AccessGuard):
    """A ``viser.ViserServer`` on ``host:port`` whose every request passes ``guard``.

    Raises
    ------
    RuntimeError
        When viser built its server without the guard (its internals changed): nothing is left
        listening.
    """
    import rich
    import viser

    global _armed
    console = rich.get_console()
    with _build_lock:
        websockets.asyncio.server.serve = _serve  # type: ignore[misc,assignment]
        _armed = guard
        # viser prints its address without the token, which would only answer 403
        quiet, console.quiet = console.quiet, True
        try:
            server = viser.ViserServer(host=host, port=port, verbose=False)
        finally:
            console.quiet = quiet
            _armed = None
            websockets.asyncio.server.serve = _original_serve  # type: ignore[misc]
    if not guard.installed:
        server.stop()
        raise RuntimeError(
            f"viser {viser.__version__} built its server without oirrt3d's access check; "
            "the viewer needs the viser version pyproject.toml pins"
        )
    return server
