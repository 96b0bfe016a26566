"""Chunk leases: claim, heartbeat, fenced frame updates, settle, reap and reconcile.

Who calls it: workers (``worker.py``) and the reaper thread of ``hdjade serve``.
A claim takes a job hint whose ticket is the job's current one and leases the job's next
chunk — a re-queued chunk whose back-off has passed, else the next ``chunk_size`` frames
of its spec, whose chunk and frame rows are made then — with a fresh token and expiry,
and puts one hint back while the job has more work (``queue.py``, ``scheduling.py``); the
reaper side (``reap``, ``reconcile``, ``worker_lost``) is mixed in from ``recovery.py``.
Every later write by the holder is fenced by that token: once a reaper, a retry, a resume or a cancel has changed or revoked the token, a slow or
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
from .db import Chunk, Database, Frame, Job
from .errors import ChunkStopped, LeaseLost, ServiceError
from .frame_notes import WarningLog, bounded_warnings
from .queue import ChunkQueue, JobHint
from .recovery import LeaseRecovery
from .scheduling import REHINT_S, has_work, next_chunk, unhanded_chunks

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


class Leases(LeaseRecovery):
    def __init__(self, db: Database, queue: ChunkQueue, worker_id: str, lease_s: float,
                 max_attempts: int):
        self.db, self.queue, self.worker_id = db, queue, worker_id
        self.lease_s, self.max_attempts = lease_s, max_attempts
        self._warned = WarningLog()

    # --- holder side -----------------------------------------------------------
    def claim(self, hint: JobHint) -> ChunkPlan | None:
        """Lease the job's next chunk for this worker, or None when the hint is stale or
        the job has nothing ready."""
        token, now = uuid.uuid4().hex, time.time()
        with self.db.session() as s:
            job = self.db.lock_job(s, hint.job_id)  # lock order: job first
            if job is None or job.state not in ("queued", "running") \
                    or hint.ticket != (job.hint_ticket or 0):
                return None
            chunk = next_chunk(s, job, now)
            if chunk is None:
                return None
            chunk.state, chunk.lease_token, chunk.lease_expires = "leased", token, now + self.lease_s
            chunk.worker_id, chunk.attempts, chunk.started_at = self.worker_id, chunk.attempts + 1, now
            if job.state == "queued":
                job.state, job.started_at = "running", now
            job.hint_due, job.rehints = now + REHINT_S, 0
            more = has_work(s, job)
            frames = s.scalars(select(Frame).where(Frame.chunk_id == chunk.id)
                               .order_by(Frame.index)).all()
            plan = ChunkPlan(Lease(chunk.id, job.id, token, chunk.attempts),
                             json.loads(job.options_json),
                             tuple(FramePlan(f.id, f.index, f.time_code, f.path, f.state,
                                             f.attempts, f.started_at) for f in frames),
                             json.loads(job.policy_json or "{}"))
            self.db.log(s, "claimed", f"chunk {chunk.index} claimed (attempt {chunk.attempts})",
                        job.id, source=self.worker_id)
            refill = (job.id, job.hint_ticket or 0, job.priority)
        if more:
            self._put(*refill)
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
                warnings = bounded_warnings((stats or {}).get("warnings") or [])
                tiles = (stats or {}).get("tiles") or 1
                s.execute(update(Frame).where(Frame.id == done.frame_id)
                          .values(state="done", wall_ms=wall, skipped=skipped,
                                  worker_id=self.worker_id, finished_at=now,
                                  warnings_json=json.dumps(warnings) if warnings else None,
                                  **({"tiles_done": tiles, "tiles_total": tiles}
                                     if tiles > 1 else {})))
                what = "found valid, kept" if skipped else f"rendered in {wall or 0:.0f} ms"
                note = f" with {len(warnings)} warning(s)" if warnings else ""
                self.db.log(s, "frame", f"frame {done.index} (t={_t(done.time_code)}) "
                            f"{what}{note}", lease.job_id, source=self.worker_id)
                for warning in self._warned.first_seen(lease.job_id, warnings):
                    self.db.log(s, "warning", warning, lease.job_id, level="warning",
                                source=self.worker_id)
            error = _fence_error(row, lease, ("leased",)) if start is not None else None
            if start is not None and error is None:
                s.execute(update(Frame).where(Frame.id == start.frame_id)
                          .values(state="rendering", attempts=Frame.attempts + 1,
                                  worker_id=self.worker_id,
                                  started_at=func.coalesce(Frame.started_at, now)))
        if error is not None:
            raise error

    def frame_progress(self, lease: Lease, frame: FramePlan, done: int, total: int) -> None:
        """Tiles drawn of the frame in flight (``/healthz`` counts them as progress)."""
        with self.db.session() as s:
            s.execute(update(Frame).where(Frame.id == frame.frame_id, Frame.state == "rendering",
                                          Frame.worker_id == self.worker_id)
                      .values(tiles_done=done, tiles_total=total, progress_at=time.time()))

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
            if left == 0 and not unhanded_chunks(job) and job.state in ("queued", "running"):
                job.state, job.finished_at = "done", time.time()
                claims.release(s, job.id)
                self.db.log(s, "done", f"job {job.id} done", job.id, source=self.worker_id)

    def retry(self, lease: Lease, reason: str, delay: float = 0.0) -> bool:
        """Requeue after a retryable error (claimable again after ``delay`` s); fail the
        job once attempts are used up. True when requeued."""
        with self.db.session() as s:
            job = self.db.lock_job(s, lease.job_id)
            chunk = s.get(Chunk, lease.chunk_id)
            if chunk is None or chunk.lease_token != lease.token or chunk.state != "leased":
                return False
            if chunk.attempts >= self.max_attempts:
                self._fail_job(s, lease.job_id, f"chunk {chunk.index}: {reason} "
                               f"(gave up after {chunk.attempts} attempts)")
                return False
            self._requeue_chunk(s, chunk, reason, delay)
            hint = (job.id, job.hint_ticket or 0, job.priority)
        self._put(*hint, delay=delay)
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
                self._requeue_chunk(s, chunk, "worker shut down")
                job = s.get(Job, lease.job_id)
                hint = (job.id, job.hint_ticket or 0, job.priority)
            else:
                if chunk.state == "paused":  # a pause is not a failed attempt either
                    chunk.attempts = max(0, chunk.attempts - 1)
                    s.execute(update(Frame).where(Frame.chunk_id == chunk.id,
                                                  Frame.state == "rendering")
                              .values(state="queued"))
                chunk.lease_token = chunk.lease_expires = None
                return
        self._put(*hint)

    # --- helpers ---------------------------------------------------------------
    @staticmethod
    def _lease_of(row) -> Lease:
        return Lease(row.id, row.job_id, row.lease_token, row.attempts)

    @staticmethod
    def _owned(lease: Lease):
        return (Chunk.lease_token == lease.token) & (Chunk.state == "leased")

    def _put(self, job_id: str, ticket: int, priority: int, delay: float = 0.0) -> None:
        try:
            self.queue.put(job_id, ticket, priority, delay=delay or None)
        except Exception as e:  # noqa: BLE001 - committed: reconcile hints the job again
            log.warning("queue unavailable (%s): job %s will be hinted by reconcile", e, job_id)

    def _requeue_chunk(self, s, chunk: Chunk, reason: str, delay: float = 0.0) -> None:
        now = time.time()
        chunk.state, chunk.queued_at = "queued", now
        chunk.not_before = now + delay if delay else None
        chunk.lease_token = chunk.lease_expires = chunk.worker_id = None
        chunk.error = reason
        s.execute(update(Frame).where(Frame.chunk_id == chunk.id, Frame.state == "rendering")
                  .values(state="queued"))
        self.db.log(s, "retry", f"chunk {chunk.index} requeued: {reason}", chunk.job_id,
                    level="warning", source=self.worker_id)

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
