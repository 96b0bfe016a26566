"""Recovery: the reaper side of the leases — a dead worker's chunks, expired leases and jobs
whose hints were lost come back to the queue.

Who calls it: every worker between chunks and the reaper thread of ``hdjade serve``
(through ``leases.Leases``, which mixes this in). The passes are incremental: ``reap``
reads expired leases through the chunks' state/expiry index and ``reconcile`` a bounded
batch of jobs whose hint is overdue (``scheduling.REHINT_S``, doubling each time); neither
reads the queue, and neither costs more for a big job than for a small one.
"""

from __future__ import annotations

import logging
import time

from sqlalchemy import func, or_, select, update

from .db import Chunk, Job, Worker
from .scheduling import rehint_due, waiting_work

log = logging.getLogger(__name__)


class LeaseRecovery:
    """Methods of ``Leases`` that act on other holders' chunks (``retry``, ``stop``,
    ``_put`` and ``_lease_of`` are the holder side's, in leases.py)."""

    def worker_lost(self, worker_id: str, reason: str) -> int:
        """A worker known to be dead (its supervisor saw the process exit): its chunks come
        back now instead of when their leases expire. Returns how many."""
        with self.db.session() as s:
            rows = s.execute(select(Chunk.id, Chunk.job_id, Chunk.lease_token, Chunk.attempts)
                             .where(Chunk.worker_id == worker_id,
                                    Chunk.state.in_(("leased", "paused")),
                                    Chunk.lease_token.is_not(None))).all()
            s.execute(update(Worker).where(Worker.id == worker_id)
                      .values(state="offline", chunk_id=None))
        for row in rows:
            lease = self._lease_of(row)
            if not self.retry(lease, reason):
                self.stop(lease, shutdown=False)  # paused: its frames go back to queued
        return len(rows)

    def reap(self, now: float | None = None, batch: int = 100) -> int:
        """Expired leases (at most ``batch``, read through the state/expiry index) → retry,
        or fail when attempts are used up. Safe to run anywhere, any number of times: each
        step is conditional on the token it read."""
        now = time.time() if now is None else now
        with self.db.session() as s:
            expired = s.execute(select(Chunk.id, Chunk.job_id, Chunk.lease_token,
                                       Chunk.attempts, Chunk.worker_id)
                                .where(Chunk.state == "leased", Chunk.lease_expires < now)
                                .limit(batch)).all()
        for row in expired:
            lease = self._lease_of(row)
            if self.retry(lease, f"lease expired (worker {row.worker_id} lost)"):
                log.warning("chunk %s: lease of %s expired, requeued", row.id, row.worker_id)
            with self.db.session() as s:  # silent for a whole lease: show it offline
                s.execute(update(Worker).where(Worker.id == row.worker_id,
                                               Worker.last_seen < now - self.lease_s)
                          .values(state="offline", chunk_id=None))
        return len(expired)

    def reconcile(self, now: float | None = None, batch: int = 100) -> int:
        """Jobs with waiting work whose hint is overdue (no claim for ``REHINT_S``,
        doubling with each re-hint: its hints were lost, or it waits behind others) get
        one more hint; at most ``batch`` per pass, oldest first, without reading the
        queue. Returns how many."""
        if self.queue.immediate:
            return 0
        now = time.time() if now is None else now
        with self.db.read() as s:
            rows = s.execute(select(Job.id, Job.hint_ticket, Job.priority, Job.rehints)
                             .where(Job.state.in_(("queued", "running")),
                                    or_(Job.hint_due < now, Job.hint_due.is_(None)),
                                    waiting_work())
                             .order_by(Job.hint_due).limit(batch)).all()
        count = 0
        for row in rows:
            rehints = (row.rehints or 0) + 1
            with self.db.session() as s:  # one row per transaction: no lock-order cycles
                n = s.execute(update(Job).where(Job.id == row.id,
                                                func.coalesce(Job.hint_ticket, 0) ==
                                                (row.hint_ticket or 0))
                              .values(hint_due=rehint_due(now, rehints),
                                      rehints=rehints)).rowcount
            if n == 1:
                self._put(row.id, row.hint_ticket or 0, row.priority)
                count += 1
        return count

