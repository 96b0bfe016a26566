"""Chunk leases: claim, heartbeat, fenced frame updates, settle, reap and reconcile.

Who calls it: workers (``worker.py``) and the reaper thread of ``hdjade serve``.
A claim moves a chunk ``queued → leased`` only if the message's ticket is current and
gives it a fresh token and expiry. Every later write by the holder is fenced by that token:
once a reaper, a retry, a resume or a cancel has changed or revoked the token, a slow or
stalled holder's writes match no row and change nothing. Files are fenced too: a frame's
temp file is renamed into place inside ``advance``'s transaction, under the job's lock,
right after the token compare-and-set — so a frozen worker that wakes after its lease was
taken over never replaces the new holder's frame. Cancel revokes the token (the frame in
flight is aborted and never published); pause keeps it (the frame in flight finishes).
"""

from __future__ import annotations

import json
import logging
import time
import uuid
from dataclasses import dataclass

from sqlalchemy import func, select, update

from . import claims
from .db import Chunk, Database, Frame, Job, Worker
from .errors import ChunkStopped, LeaseLost, ServiceError
from .queue import ChunkMessage, ChunkQueue

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Lease:
    chunk_id: int
    job_id: str
    token: str
    attempt: int


@dataclass(frozen=True)
class FramePlan:
    frame_id: int
    index: int
    time_code: float | None   # None: USD's default time (rendered as NaN)
    path: str
    state: str
    attempts: int
    started_at: float | None


@dataclass(frozen=True)
class ChunkPlan:
    lease: Lease
    options: dict
    frames: tuple[FramePlan, ...]
    policy: dict  # the job's roots: {"input_roots": [...], "output_roots": [...]}


class Leases:
    def __init__(self, db: Database, queue: ChunkQueue, worker_id: str, lease_s: float,
                 max_attempts: int):
        self.db, self.queue, self.worker_id = db, queue, worker_id
        self.lease_s, self.max_attempts = lease_s, max_attempts

    # --- holder side -----------------------------------------------------------
    def claim(self, msg: ChunkMessage) -> ChunkPlan | None:
        """Lease the chunk for this worker, or None when the message is stale."""
        token, now = uuid.uuid4().hex, time.time()
        with self.db.session() as s:
            job_id = s.scalar(select(Chunk.job_id).where(Chunk.id == msg.chunk_id))
            if job_id is None or self.db.lock_job(s, job_id) is None:  # lock order: job first
                return None
            n = s.execute(update(Chunk)
                          .where(Chunk.id == msg.chunk_id, Chunk.state == "queued",
                                 Chunk.ticket == msg.ticket)
                          .values(state="leased", lease_token=token,
                                  lease_expires=now + self.lease_s, worker_id=self.worker_id,
                                  attempts=Chunk.attempts + 1, started_at=now)).rowcount
            if n != 1:
                return None
            chunk = s.get(Chunk, msg.chunk_id)
            job = s.get(Job, chunk.job_id)
            if job.state == "queued":
                job.state, job.started_at = "running", now
            frames = s.scalars(select(Frame).where(Frame.chunk_id == chunk.id)
                               .order_by(Frame.index)).all()
            plan = ChunkPlan(Lease(chunk.id, job.id, token, chunk.attempts),
                             json.loads(job.options_json),
                             tuple(FramePlan(f.id, f.index, f.time_code, f.path, f.state,
                                             f.attempts, f.started_at) for f in frames),
                             json.loads(job.policy_json or "{}"))
            self.db.log(s, "claimed", f"chunk {chunk.index} claimed (attempt {chunk.attempts})",
                        job.id, source=self.worker_id)
        return plan

    def heartbeat(self, lease: Lease) -> bool:
        """Renew the lease; False when it is no longer ours to renew."""
        with self.db.session() as s:
            return s.execute(update(Chunk)
                             .where(Chunk.id == lease.chunk_id,
                                    Chunk.lease_token == lease.token, Chunk.state == "leased")
                             .values(lease_expires=time.time() + self.lease_s)).rowcount == 1

    def check(self, lease: Lease) -> None:
        """Raise LeaseLost or ChunkStopped unless the chunk is still leased to us."""
        error = self.interrupted(lease, allow=("leased",))
        if error is not None:
            raise error

    def interrupted(self, lease: Lease, allow=("leased", "paused")) -> ServiceError | None:
        """Why the holder must abandon the frame in flight — its token was revoked or
        taken over, or the chunk was canceled or failed — or None (a pause lets the frame
        finish). A read, cheap enough to poll while a frame renders."""
        with self.db.read() as s:
            row = s.execute(select(Chunk.state, Chunk.lease_token)
                            .where(Chunk.id == lease.chunk_id)).first()
        return _fence_error(row, lease, allow)

    def advance(self, lease: Lease, done: FramePlan | None = None, stats: dict | None = None,
                start: FramePlan | None = None, skipped: bool = False, publish=None) -> None:
        """One transaction per frame on the worker's critical path: publish and record
        ``done``, mark ``start`` as rendering. Under the job's lock (every token change
        takes it first) the token is compared; only if it is still ours and the chunk is
        leased or paused does ``publish()`` (the temp file's rename) run and the frame count
        as done. ``start`` needs the chunk to be ``leased``. Raises LeaseLost / ChunkStopped;
        when ``done`` is refused nothing of this call is committed."""
        now = time.time()
        with self.db.session() as s:
            self.db.lock_job(s, lease.job_id)
            row = s.execute(select(Chunk.state, Chunk.lease_token)
                            .where(Chunk.id == lease.chunk_id)).first()
            if done is not None:
                refused = _fence_error(row, lease, ("leased", "paused"))
                if refused is not None:
                    raise refused
                if publish is not None:
                    publish()
                wall = (stats or {}).get("wall_ms")
                s.execute(update(Frame).where(Frame.id == done.frame_id)
                          .values(state="done", wall_ms=wall, skipped=skipped,
                                  worker_id=self.worker_id, finished_at=now))
                what = "found valid, kept" if skipped else f"rendered in {wall or 0:.0f} ms"
                self.db.log(s, "frame", f"frame {done.index} (t={_t(done.time_code)}) {what}",
                            lease.job_id, source=self.worker_id)
            error = _fence_error(row, lease, ("leased",)) if start is not None else None
            if start is not None and error is None:
                s.execute(update(Frame).where(Frame.id == start.frame_id)
                          .values(state="rendering", attempts=Frame.attempts + 1,
                                  worker_id=self.worker_id,
                                  started_at=func.coalesce(Frame.started_at, now)))
        if error is not None:
            raise error

    def frame_started(self, lease: Lease, frame: FramePlan) -> None:
        self.advance(lease, start=frame)

    def frame_done(self, lease: Lease, frame: FramePlan, stats: dict | None,
                   skipped: bool = False, publish=None) -> None:
        self.advance(lease, done=frame, stats=stats, skipped=skipped, publish=publish)

    def complete(self, lease: Lease) -> None:
        with self.db.session() as s:
            job = self.db.lock_job(s, lease.job_id)
            n = s.execute(update(Chunk).where(Chunk.id == lease.chunk_id, self._owned(lease))
                          .values(state="done", lease_token=None, lease_expires=None,
                                  finished_at=time.time())).rowcount
            if n != 1:
                raise LeaseLost(f"chunk {lease.chunk_id}: lease taken over")
            left = s.scalar(select(func.count()).select_from(Chunk)
                            .where(Chunk.job_id == job.id, Chunk.state != "done"))
            if left == 0 and job.state in ("queued", "running"):
                job.state, job.finished_at = "done", time.time()
                claims.release(s, job.id)
                self.db.log(s, "done", f"job {job.id} done", job.id, source=self.worker_id)

    def retry(self, lease: Lease, reason: str, delay: float = 0.0) -> bool:
        """Requeue after a retryable error; fail the job once attempts are used up.
        True when requeued."""
        with self.db.session() as s:
            self.db.lock_job(s, lease.job_id)
            chunk = s.get(Chunk, lease.chunk_id)
            if chunk is None or chunk.lease_token != lease.token or chunk.state != "leased":
                return False
            if chunk.attempts >= self.max_attempts:
                self._fail_job(s, lease.job_id, f"chunk {chunk.index}: {reason} "
                               f"(gave up after {chunk.attempts} attempts)")
                return False
            ticket = self._requeue_chunk(s, chunk, reason)
            priority = chunk.priority
        self.queue.put(lease.chunk_id, ticket, priority, delay=delay or None)
        return True

    def fail(self, lease: Lease, reason: str) -> None:
        """Fail the whole job at once (a user error no retry can fix)."""
        with self.db.session() as s:
            self.db.lock_job(s, lease.job_id)
            chunk = s.get(Chunk, lease.chunk_id)
            if chunk is not None and chunk.lease_token == lease.token:
                self._fail_job(s, lease.job_id, reason)

    def stop(self, lease: Lease, shutdown: bool) -> None:
        """The holder stops: on shutdown give the chunk back to the queue (not counted as an
        attempt); when paused put unfinished frames back; when cancelled/failed, nothing."""
        with self.db.session() as s:
            self.db.lock_job(s, lease.job_id)
            chunk = s.get(Chunk, lease.chunk_id)
            if chunk is None or chunk.lease_token != lease.token:
                return
            if chunk.state == "leased" and shutdown:
                chunk.attempts = max(0, chunk.attempts - 1)
                ticket, priority = self._requeue_chunk(s, chunk, "worker shut down"), chunk.priority
            else:
                if chunk.state == "paused":  # a pause is not a failed attempt either
                    chunk.attempts = max(0, chunk.attempts - 1)
                    s.execute(update(Frame).where(Frame.chunk_id == chunk.id,
                                                  Frame.state == "rendering")
                              .values(state="queued"))
                chunk.lease_token = chunk.lease_expires = None
                return
        self.queue.put(lease.chunk_id, ticket, priority)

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
            lease = Lease(row.id, row.job_id, row.lease_token, row.attempts)
            if not self.retry(lease, reason):
                self.stop(lease, shutdown=False)  # paused: its frames go back to queued
        return len(rows)

    # --- reaper side -----------------------------------------------------------
    def reap(self, now: float | None = None) -> int:
        """Expired leases → retry (or fail when attempts are used up). Safe to run anywhere,
        any number of times: each step is conditional on the token it read."""
        now = time.time() if now is None else now
        with self.db.session() as s:
            expired = s.execute(select(Chunk.id, Chunk.job_id, Chunk.lease_token,
                                       Chunk.attempts, Chunk.worker_id)
                                .where(Chunk.state == "leased", Chunk.lease_expires < now)).all()
        for row in expired:
            lease = Lease(row.id, row.job_id, row.lease_token, row.attempts)
            if self.retry(lease, f"lease expired (worker {row.worker_id} lost)"):
                log.warning("chunk %s: lease of %s expired, requeued", row.id, row.worker_id)
            with self.db.session() as s:  # silent for a whole lease: show it offline
                s.execute(update(Worker).where(Worker.id == row.worker_id,
                                               Worker.last_seen < now - self.lease_s)
                          .values(state="offline", chunk_id=None))
        return len(expired)

    def reconcile(self, grace_s: float = 2.0) -> int:
        """Queued chunks with no message in the queue (lost by a crash between commit and
        enqueue, or by a consumer killed after dequeue) get a fresh ticket and message."""
        if self.queue.immediate:
            return 0
        pending = {(m.chunk_id, m.ticket) for m in self.queue.pending()}
        with self.db.session() as s:
            rows = s.execute(select(Chunk.id, Chunk.ticket, Chunk.priority)
                             .where(Chunk.state == "queued",
                                    Chunk.queued_at < time.time() - grace_s)).all()
        count = 0
        for row in rows:
            if (row.id, row.ticket) in pending:
                continue
            with self.db.session() as s:  # one row per transaction: no lock-order cycles
                n = s.execute(update(Chunk).where(Chunk.id == row.id, Chunk.state == "queued",
                                                  Chunk.ticket == row.ticket)
                              .values(ticket=row.ticket + 1)).rowcount
            if n == 1:
                self.queue.put(row.id, row.ticket + 1, row.priority)
                count += 1
        return count

    # --- helpers ---------------------------------------------------------------
    @staticmethod
    def _owned(lease: Lease):
        return (Chunk.lease_token == lease.token) & (Chunk.state == "leased")

    def _requeue_chunk(self, s, chunk: Chunk, reason: str) -> int:
        chunk.state, chunk.ticket, chunk.queued_at = "queued", chunk.ticket + 1, time.time()
        chunk.lease_token = chunk.lease_expires = chunk.worker_id = None
        chunk.error = reason
        s.execute(update(Frame).where(Frame.chunk_id == chunk.id, Frame.state == "rendering")
                  .values(state="queued"))
        self.db.log(s, "retry", f"chunk {chunk.index} requeued: {reason}", chunk.job_id,
                    level="warning", source=self.worker_id)
        return chunk.ticket

    def _fail_job(self, s, job_id: str, reason: str) -> None:
        job = s.get(Job, job_id)
        if job.state in ("done", "failed", "canceled"):
            return
        job.state, job.error, job.finished_at = "failed", reason, time.time()
        s.execute(update(Chunk).where(Chunk.job_id == job_id, Chunk.state != "done")
                  .values(state="failed", error=reason))
        claims.release(s, job_id)
        s.execute(update(Frame).where(Frame.job_id == job_id, Frame.state != "done")
                  .values(state="failed"))
        self.db.log(s, "failed", f"job {job_id} failed: {reason}", job_id, level="error",
                    source=self.worker_id)


def _fence_error(row, lease: Lease, allow) -> ServiceError | None:
    if row is None or row.lease_token != lease.token:
        return LeaseLost(f"chunk {lease.chunk_id}: lease taken over or revoked")
    if row.state not in allow:
        return ChunkStopped(f"chunk {lease.chunk_id} is {row.state}")
    return None


def _t(time_code: float | None) -> str:
    return "default" if time_code is None else f"{time_code:g}"
