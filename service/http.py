"""HTTP hardening around the API: what reaches the app, and how long a connection may idle.
``api.create_app`` wraps the app in :class:`Guard` (pure ASGI, so server-sent events still
stream); ``server.serve`` runs uvicorn with :func:`guarded_protocol`.
Host allow-list, headers, body and connection limits: docs/service.md § service/http.py.
"""

from __future__ import annotations

import json

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from .config import ServiceConfig

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
MONITOR_CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
               "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'none'; "
               "frame-ancestors 'none'")
# an over-limit body up to this many times the limit is read (and dropped) before the 413,
# so a client that sends it whole gets the answer instead of a connection reset; larger
# ones are refused from the headers alone and the connection closed
DRAIN_FACTOR = 8


def allowed_hosts(config: ServiceConfig) -> tuple[str, ...] | None:
    """Host names answered; None = any (a public bind without a configured list: the token
    guards it)."""
    if config.allowed_hosts:
        return tuple(h.lower() for h in config.allowed_hosts) + LOOPBACK_NAMES
    if config.is_loopback:
        return LOOPBACK_NAMES + ((config.host.lower(),) if config.host else ())
    return None


def host_name(header: str) -> str:
    """``Host`` header → name without the port (``[::1]:8642`` → ``::1``)."""
    header = header.strip().lower()
    if header.startswith("["):
        return header[1:].split("]", 1)[0]
    return header.rsplit(":", 1)[0] if header.count(":") == 1 else header


class Guard:
    """ASGI middleware: Host allow-list, body limit, security headers."""

    def __init__(self, app, config: ServiceConfig):
        self.app = app
        self.hosts = allowed_hosts(config)
        self.max_body = config.max_body_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in scope["headers"]}
        problem = self._refuse(scope, headers)
        if problem is not None:
            if problem[0] == 413 and int(headers["content-length"]) <= DRAIN_FACTOR * self.max_body:
                await _drain(receive)   # a client still sending would see a reset, not the 413
            return await _plain_error(send, *problem)
        csp = MONITOR_CSP

        async def with_headers(message):
            if message["type"] == "http.response.start":
                message["headers"] = list(message.get("headers", [])) + [
                    (b"content-security-policy", csp.encode()),
                    (b"x-frame-options", b"DENY"), (b"x-content-type-options", b"nosniff"),
                    (b"referrer-policy", b"no-referrer")]
            await send(message)
        await self.app(scope, receive, with_headers)

    def _refuse(self, scope, headers) -> tuple[int, str] | None:
        if self.hosts is not None and host_name(headers.get("host", "")) not in self.hosts:
            return 400, "Host header not allowed (the service answers only its own names)"
        if scope["method"] in ("POST", "PUT", "PATCH"):
            length = headers.get("content-length")
            if length is None:
                if "chunked" in headers.get("transfer-encoding", "").lower():
                    return 411, "a request body needs a Content-Length"
            elif not length.isdigit():
                return 400, "bad Content-Length"
            elif int(length) > self.max_body:
                return 413, f"request body of {length} bytes: at most {self.max_body}"
        return None


async def _drain(receive) -> None:
    """Read and drop a request body (bounded by the caller)."""
    while True:
        message = await receive()
        if message["type"] != "http.request" or not message.get("more_body", False):
            return


async def _plain_error(send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close"),
                            (b"x-frame-options", b"DENY")]})
    await send({"type": "http.response.body", "body": body})


def guarded_protocol(config: ServiceConfig) -> type:
    """uvicorn's h11 protocol with a header deadline and a connection cap."""

    class GuardedH11Protocol(H11Protocol):
        header_timeout_s = config.http_header_timeout_s
        max_connections = config.http_max_connections

        def connection_made(self, transport):
            super().connection_made(transport)
            if len(self.connections) > self.max_connections and not self._evict_idlest():
                transport.close()  # all busy: connection_lost removes it from the set
                return
            self._arm_header_deadline()

        def _evict_idlest(self) -> bool:
            idle = [c for c in self.connections if c is not self
                    and getattr(c, "_header_deadline", None) is not None
                    and not c.transport.is_closing()]
            if not idle:
                return False
            min(idle, key=lambda c: c._idle_since).transport.close()
            return True

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            if self.conn.their_state is not h11.IDLE:  # a whole request head arrived
                self._disarm_header_deadline()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            self._arm_header_deadline()  # the next request's head has the same deadline

        def connection_lost(self, exc):
            self._disarm_header_deadline()
            super().connection_lost(exc)

        def _arm_header_deadline(self) -> None:
            self._disarm_header_deadline()
            self._idle_since = self.loop.time()
            self._header_deadline = self.loop.call_later(self.header_timeout_s,
                                                         self._header_timeout)

        def _disarm_header_deadline(self) -> None:
            handle = getattr(self, "_header_deadline", None)
            if handle is not None:
                handle.cancel()
                self._header_deadline = None

        def _header_timeout(self) -> None:
            self._header_deadline = None
            if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
                self.transport.close()

    return GuardedH11Protocol


def uvicorn_limits(config: ServiceConfig) -> dict:
    """Keyword arguments for ``uvicorn.Config``."""
    # uvicorn's limit_concurrency counts connections: only a safety net above our cap.
    return {"http": guarded_protocol(config), "timeout_keep_alive": config.http_keep_alive_s,
            "limit_concurrency": config.http_max_connections + 1,
            "h11_max_incomplete_event_size": 64 * 1024, "backlog": 256}
