"""The chunk queue: a narrow interface over Huey; the URL picks the storage.

``sqlite:///path`` → ``SqliteHuey`` (embedded, no server), ``redis://…`` →
``PriorityRedisHuey`` (plain RedisHuey has no priorities), ``memory://`` → Huey immediate
mode (``put`` runs the handler inline: tests step the queue without sleeps).

A message is only a hint — ``render_chunk(chunk_id, ticket)``. The tables in ``db.py`` own
the truth: a worker claims the chunk only if its state is ``queued`` and its ticket still
matches, so a stale, duplicated or re-prioritised message is dropped harmlessly. Huey loses
a message whose consumer is killed mid-task; leases and ``reconcile`` cover that.
Higher ``priority`` is dequeued first on both storages; equal priorities are FIFO.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable
from urllib.parse import urlsplit

from .errors import ConfigError

log = logging.getLogger(__name__)
TASK_NAME = "render_chunk"


@dataclass(frozen=True)
class ChunkMessage:
    chunk_id: int
    ticket: int


Handler = Callable[[ChunkMessage], None]


class ChunkQueue:
    """Owns one Huey instance. Not shared across a fork: each process makes its own.
    The worker ``bind``s its handler, then calls ``run_next`` in its loop."""

    def __init__(self, url: str, name: str = "hdjade"):
        self.url = url
        self.name = name
        self.huey = _make_huey(url, name)
        self._handler: Handler | None = None
        self._task = self.huey.task(retries=0, name=TASK_NAME)(self._dispatch)

    @property
    def immediate(self) -> bool:
        return self.huey.immediate

    @property
    def blocking(self) -> bool:
        return getattr(self.huey.storage, "blocking", False) and not self.immediate

    def bind(self, handler: Handler) -> None:
        self._handler = handler

    def put(self, chunk_id: int, ticket: int, priority: int = 0, delay: float | None = None):
        """Enqueue one chunk hint; ``delay`` seconds go through Huey's schedule."""
        kwargs = {"priority": int(priority)}
        if delay:
            kwargs["delay"] = float(delay)
        self.huey.enqueue(self._task.s(int(chunk_id), int(ticket), **kwargs))

    def run_next(self, timeout: float, poll: float = 0.2) -> bool:
        """Move due scheduled hints to the queue, then execute at most one message,
        waiting up to ``timeout`` seconds. True when a message was handled."""
        deadline = time.monotonic() + timeout
        while True:
            self._promote_scheduled()
            task = self.huey.dequeue()
            if task is not None:
                self.huey.execute(task)
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            if not self.blocking:  # Redis BZPOPMIN already waited read_timeout
                time.sleep(min(poll, left))

    def pending(self) -> list[ChunkMessage]:
        """Messages waiting in the queue or the schedule (for ``reconcile``)."""
        tasks = list(self.huey.pending()) + list(self.huey.scheduled())
        return [ChunkMessage(int(t.args[0]), int(t.args[1])) for t in tasks
                if t.name == TASK_NAME and len(t.args) == 2]

    def size(self) -> int:
        return self.huey.pending_count() + self.huey.scheduled_count()

    def flush(self) -> None:
        self.huey.storage.flush_all()

    def close(self) -> None:
        close = getattr(self.huey.storage, "close", None)
        if close:
            close()
        pool = getattr(self.huey.storage, "pool", None)
        if pool is not None:
            pool.disconnect()

    def _promote_scheduled(self) -> None:
        if self.immediate:
            return
        for task in self.huey.read_schedule():
            self.huey.enqueue(task)

    def _dispatch(self, chunk_id: int, ticket: int) -> None:
        if self._handler is None:
            log.error("chunk %s dequeued by a process with no handler; dropped", chunk_id)
            return
        self._handler(ChunkMessage(chunk_id, ticket))


def _make_huey(url: str, name: str):
    from huey import MemoryHuey, PriorityRedisHuey, SqliteHuey

    parts = urlsplit(url)
    common = {"results": False, "utc": True}
    if parts.scheme == "memory":
        return MemoryHuey(name, immediate=True, **common)
    if parts.scheme == "sqlite":
        # SQLAlchemy's convention: sqlite:///relative/path, sqlite:////absolute/path
        path = url[len("sqlite:///"):] if url.startswith("sqlite:///") else ""
        if not path:
            raise ConfigError(f"queue URL {url!r}: needs a file path (sqlite:////abs/queue.db)")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        return SqliteHuey(name, filename=path, **common)
    if parts.scheme in ("redis", "rediss"):
        return PriorityRedisHuey(name, url=url, blocking=True, read_timeout=1, **common)
    raise ConfigError(f"queue URL {url!r}: scheme must be sqlite, redis or memory")
