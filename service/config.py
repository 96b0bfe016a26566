"""Service configuration: one frozen dataclass with documented defaults and ``validate()``.

Precedence (resolved in the CLI, nothing read at import time):
defaults → environment (``HDJADE_DATA_DIR``, ``HDJADE_QUEUE_URL``, ``HDJADE_DB_URL``,
``HDJADE_TOKEN``) → command-line flags.

URLs pick the engines: ``sqlite:///…/queue.db`` → Huey ``SqliteHuey`` (embedded default),
``redis://host:port/db`` → ``PriorityRedisHuey``, ``memory://`` → Huey immediate mode (tests);
``sqlite:///…/state.db`` → SQLite in WAL mode (default), ``postgresql+psycopg://…`` → PostgreSQL.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import os
import re
from dataclasses import dataclass
from pathlib import Path

from delegate.limits import MAX_FRAMES

from .errors import ConfigError

DEFAULT_PORT = 8642
DEFAULT_DATA_DIR = "~/.local/share/hdjade/service"
_QUEUE_SCHEMES = ("sqlite", "redis", "rediss", "memory")
_DB_SCHEMES = ("sqlite", "postgresql", "postgresql+psycopg")


@dataclass(frozen=True)
class ServiceConfig:
    # --- storage ---------------------------------------------------------------
    data_dir: str = DEFAULT_DATA_DIR   # embedded queue/state databases, thumbnails, logs
    queue_url: str | None = None       # None → sqlite:///<data_dir>/queue.db
    db_url: str | None = None          # None → sqlite:///<data_dir>/state.db
    queue_name: str = "hdjade"         # Huey name: Redis key prefix / SQLite queue column
    # --- HTTP ------------------------------------------------------------------
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    token: str | None = None           # bearer token; required when host is not loopback
    allowed_hosts: tuple[str, ...] = ()  # Host headers answered (DNS rebinding); empty:
                                       # loopback names on a loopback bind, any host (with
                                       # the token) on a public one
    max_body_bytes: int = 1 << 20      # request bodies above this answer 413
    http_header_timeout_s: float = 10.0  # a connection must send a request's headers in this
    http_keep_alive_s: float = 5.0     # idle keep-alive connections are closed after this
    http_max_connections: int = 512    # at the cap a new connection replaces the idlest
    min_free_bytes: int = 512 << 20    # /healthz degrades below this free space (data, outputs)
    input_roots: tuple[str, ...] = ()  # USD files and layers must resolve inside these
    output_roots: tuple[str, ...] = () # output patterns must resolve inside these
    # --- workers and leases ----------------------------------------------------
    workers: int = 1                   # local worker processes started by `hdjade serve`
    lease_s: float = 60.0              # seconds a chunk stays leased without a heartbeat
    heartbeat_s: float = 5.0           # seconds between lease renewals (≤ lease_s / 3)
    reaper_s: float = 5.0              # seconds between scans for expired leases
    max_attempts: int = 3              # tries per chunk before the job fails
    frame_timeout_s: float = 1800.0    # a frame taking longer kills the render server
    prepare_timeout_s: float = 120.0   # opening a job's stage (layers, assets, pipeline)
                                       # taking longer kills the render server
    stall_s: float = 900.0             # /healthz says "stalled" when work waits and no
                                       # claim, frame or tile happened for this long
    default_chunk: int = 4             # frames per chunk when the submitter gives none
    poll_s: float = 0.2                # idle wait between queue polls (SQLite has no push)

    # --- derived ---------------------------------------------------------------
    @property
    def data_path(self) -> Path:
        return Path(os.path.expanduser(self.data_dir)).resolve()

    @property
    def resolved_queue_url(self) -> str:
        return self.queue_url or f"sqlite:///{self.data_path / 'queue.db'}"

    @property
    def resolved_db_url(self) -> str:
        return self.db_url or f"sqlite:///{self.data_path / 'state.db'}"

    @property
    def is_loopback(self) -> bool:
        return is_loopback_host(self.host)

    def roots(self, kind: str) -> tuple[str, ...]:
        """Allowed roots for ``input`` or ``output`` paths; default: the current directory."""
        roots = self.input_roots if kind == "input" else self.output_roots
        return tuple(os.path.realpath(os.path.expanduser(r)) for r in (roots or (os.getcwd(),)))

    def replace(self, **changes) -> ServiceConfig:
        return dataclasses.replace(self, **changes).validate()

    def validate(self) -> ServiceConfig:
        def need(cond: bool, msg: str):
            if not cond:
                raise ConfigError(f"service config: {msg}")

        need(0 < self.port < 65536, f"port {self.port} not in 1..65535")
        need(0 <= self.workers <= 256, f"workers {self.workers} not in 0..256")
        need(self.lease_s > 0 and self.heartbeat_s > 0, "lease_s and heartbeat_s must be > 0")
        need(self.heartbeat_s * 3 <= self.lease_s + 1e-9,
             f"heartbeat_s {self.heartbeat_s} must be at most lease_s/3 ({self.lease_s / 3:g})")
        need(self.reaper_s > 0 and self.poll_s > 0, "reaper_s and poll_s must be > 0")
        need(self.max_attempts >= 1, "max_attempts must be >= 1")
        need(self.frame_timeout_s > 0, "frame_timeout_s must be > 0")
        need(0 < self.prepare_timeout_s <= self.frame_timeout_s,
             "prepare_timeout_s must be > 0 and at most frame_timeout_s")
        need(self.stall_s > 0, "stall_s must be > 0")
        need(1 <= self.default_chunk <= MAX_FRAMES, f"default_chunk not in 1..{MAX_FRAMES}")
        need(re.fullmatch(r"[A-Za-z0-9_]+", self.queue_name) is not None,
             f"queue name {self.queue_name!r}: letters, digits and _ only")
        scheme = self.resolved_queue_url.split(":", 1)[0]
        need(scheme in _QUEUE_SCHEMES,
             f"queue URL {self.resolved_queue_url!r}: scheme not one of {', '.join(_QUEUE_SCHEMES)}")
        db_scheme = self.resolved_db_url.split(":", 1)[0]
        need(db_scheme in _DB_SCHEMES,
             f"db URL {self.resolved_db_url!r}: scheme not one of {', '.join(_DB_SCHEMES)}")
        need(self.is_loopback or bool(self.token),
             f"binding to {self.host or 'every interface (empty host)'} needs a token "
             f"(--token or HDJADE_TOKEN)")
        need(self.max_body_bytes >= 1024, "max_body_bytes must be >= 1024")
        need(self.http_header_timeout_s > 0 and self.http_keep_alive_s > 0,
             "HTTP timeouts must be > 0")
        need(self.http_max_connections >= 1, "http_max_connections must be >= 1")
        need(self.min_free_bytes >= 0, "min_free_bytes must be >= 0")
        return self

    @classmethod
    def from_env(cls, environ=None, **overrides) -> ServiceConfig:
        """Defaults → environment → ``overrides`` (None values are ignored)."""
        env = os.environ if environ is None else environ
        values = {
            "data_dir": env.get("HDJADE_DATA_DIR"),
            "queue_url": env.get("HDJADE_QUEUE_URL"),
            "db_url": env.get("HDJADE_DB_URL"),
            "token": env.get("HDJADE_TOKEN"),
        }
        values.update(overrides)
        return cls(**{k: v for k, v in values.items() if v is not None}).validate()


def is_loopback_host(host: str) -> bool:
    """True only for addresses that listen on loopback alone: ``""`` and ``0.0.0.0`` mean
    every interface, and a host name other than ``localhost`` may resolve anywhere."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False
