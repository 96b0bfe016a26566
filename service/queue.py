"""The chunk queue: a narrow interface over Huey; the URL picks the storage (``sqlite:///``,
``redis://``, ``memory://``: Huey's immediate mode). A message is only a hint,
``render_chunk(job_id, ticket)``; the tables in ``db.py`` own the truth.
Storages and hints: docs/service.md § service/queue.py.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

from .errors import ConfigError

log = logging.getLogger(__name__)
TASK_NAME = "render_chunk"


@dataclass(frozen=True)
class JobHint:
    job_id: str
    ticket: int


Handler = Callable[[JobHint], None]


class ChunkQueue:
    """Owns one Huey instance. Not shared across a fork: each process makes its own.
    The worker ``bind``s its handler, then calls ``run_next`` in its loop."""

    def __init__(self, url: str, name: str = "hdjade"):
        self.url = url
        self.name = name
        self.huey = _make_huey(url, name)
        self._handler: Handler | None = None
        self._task = self.huey.task(retries=0, name=TASK_NAME)(self._dispatch)
        self._deferred: list[tuple[str, int, int]] = []  # immediate mode: puts made by a
        self._draining = False                           # handler run after it returns

    @property
    def immediate(self) -> bool:
        return self.huey.immediate

    @property
    def blocking(self) -> bool:
        return getattr(self.huey.storage, "blocking", False) and not self.immediate

    def bind(self, handler: Handler) -> None:
        self._handler = handler

    def put(self, job_id: str, ticket: int, priority: int = 0, delay: float | None = None):
        """Enqueue one job hint; ``delay`` seconds go through Huey's schedule."""
        if self.immediate:
            return self._put_inline(job_id, ticket, priority)
        kwargs = {"priority": int(priority)}
        if delay:
            kwargs["delay"] = float(delay)
        self.huey.enqueue(self._task.s(str(job_id), int(ticket), **kwargs))

    def _put_inline(self, job_id: str, ticket: int, priority: int) -> None:
        """Immediate mode runs a hint at once; one put by a running handler (a refill)
        waits until that handler returns, so chunks run one after another, not nested."""
        self._deferred.append((str(job_id), int(ticket), int(priority)))
        if self._draining:
            return
        self._draining = True
        try:
            while self._deferred:
                job, ticket, priority = self._deferred.pop(0)
                self.huey.enqueue(self._task.s(job, ticket, priority=priority))
        finally:
            self._draining = False
            self._deferred.clear()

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

    def pending(self) -> list[JobHint]:
        """Hints waiting in the queue or the schedule (tests and diagnostics; the service's
        own passes never read the whole queue)."""
        tasks = list(self.huey.pending()) + list(self.huey.scheduled())
        return [JobHint(str(t.args[0]), int(t.args[1])) for t in tasks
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

    def _dispatch(self, job_id, ticket) -> None:
        if not isinstance(job_id, str):  # a chunk hint of an earlier version: reconcile
            log.debug("hint %r of an earlier version dropped", job_id)  # re-hints its job
            return
        if self._handler is None:
            log.error("hint for job %s dequeued by a process with no handler; dropped", job_id)
            return
        self._handler(JobHint(job_id, int(ticket)))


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
