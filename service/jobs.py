"""Job submission and control (pause, resume, cancel, retry, priority): the API's side.

Who calls it: the HTTP API (``api.py``) and tests. It reads and writes the tables in
``db.py`` and puts chunk hints on the queue *after* the transaction commits, so a worker
never dequeues a chunk it cannot see; a crash in between leaves a queued chunk without a
message, which ``Leases.reconcile`` re-enqueues.
"""

from __future__ import annotations

import json
import logging
import math
import time
import uuid
from dataclasses import dataclass

from sqlalchemy import select, update
from sqlalchemy.exc import DBAPIError, IntegrityError

from . import claims, recording
from .config import ServiceConfig
from .db import FINAL_JOB_STATES, Chunk, Database, Frame, Job
from .errors import (InvalidTransition, JobNotFound, JobSpecError, StateUnavailable,
                     StorageFull, storage_code)
from .paths import confine_input, confine_output_pattern
from .queue import ChunkQueue
from .validation import check_frame_paths, check_options

log = logging.getLogger(__name__)
MAX_FRAMES = 100_000  # delegate.record.MAX_FRAMES: parse_frames enforces it lazily
MAX_PRIORITY = 1000


@dataclass(frozen=True)
class JobRequest:
    """A validated submission: record options (as the renderer's dataclass) plus scheduling."""

    options: object                  # delegate.record.RecordOptions
    name: str
    chunk: int
    priority: int
    submit_key: str | None = None    # the client's Idempotency-Key


class Jobs:
    def __init__(self, config: ServiceConfig, db: Database, queue: ChunkQueue):
        self.config, self.db, self.queue = config, db, queue

    # --- submission ------------------------------------------------------------
    def validate(self, options: dict, *, name: str | None = None, chunk: int | None = None,
                 priority: int = 0, submit_key: str | None = None) -> JobRequest:
        """Check a submission without touching the database; JobSpecError/PathNotAllowed
        name the offending field or path."""
        data = dict(options)
        for key in ("usd_path", "output_pattern"):
            if not data.get(key):
                raise JobSpecError(f"missing {key}")
        data["usd_path"] = confine_input(data["usd_path"], self.config.roots("input"))
        if data.get("session_layer"):
            data["session_layer"] = confine_input(data["session_layer"],
                                                  self.config.roots("input"))
        data["output_pattern"] = confine_output_pattern(data["output_pattern"],
                                                        self.config.roots("output"))
        opts = recording.options_from_dict(data)
        check_options(opts, str(self.config.data_path))
        chunk = self.config.default_chunk if chunk is None else int(chunk)
        if not 1 <= chunk <= MAX_FRAMES:
            raise JobSpecError(f"chunk size {chunk} not in 1..{MAX_FRAMES}")
        if not -MAX_PRIORITY <= int(priority) <= MAX_PRIORITY:
            raise JobSpecError(f"priority {priority} not in -{MAX_PRIORITY}..{MAX_PRIORITY}")
        title = name or f"{data['usd_path'].rsplit('/', 1)[-1]} {(opts.frames or 'default')[:40]}"
        return JobRequest(opts, title[:200], chunk, int(priority), submit_key)

    def policy(self) -> dict:
        """The roots a job is confined to, stored with it for the render server."""
        return {"input_roots": list(self.config.roots("input")),
                "output_roots": list(self.config.roots("output"))}

    def find_submitted(self, submit_key: str | None) -> str | None:
        """The job an earlier submission with this Idempotency-Key created, if any."""
        if not submit_key:
            return None
        with self.db.read() as s:
            return s.scalar(select(Job.id).where(Job.submit_key == submit_key))

    def submit(self, request: JobRequest) -> str:
        """Create the job (its frames, chunks and output claims in one transaction), then
        queue its chunks. An enqueue failure after the commit is logged, not raised: the job
        exists and ``Leases.reconcile`` queues its chunks again."""
        frames = recording.expand_frames(request.options)
        check_frame_paths(p for _, p in frames)
        paths = [p for _, p in frames]
        claims.check_free(self.db, paths, self.config.roots("output"))
        job_id = uuid.uuid4().hex[:12]
        try:
            self._create(job_id, request, frames, paths)
        except IntegrityError:
            earlier = self.find_submitted(request.submit_key)  # the same key, concurrently
            if earlier is None:
                raise
            return earlier
        except DBAPIError as e:
            raise _database_failure(e) from e
        return job_id

    def _create(self, job_id: str, request: JobRequest, frames, paths) -> None:
        now = time.time()
        opts = request.options
        with self.db.session() as s:
            s.add(Job(id=job_id, name=request.name, state="queued", priority=request.priority,
                      usd_path=opts.usd_path, output_pattern=opts.output_pattern,
                      frame_spec=opts.frames, chunk_size=request.chunk,
                      options_json=json.dumps(recording.options_to_dict(opts)),
                      frame_count=len(frames), created_at=now, submit_key=request.submit_key,
                      policy_json=json.dumps(self.policy())))
            s.flush()
            chunks = []
            for c, start in enumerate(range(0, len(frames), request.chunk)):
                chunk = Chunk(job_id=job_id, index=c, state="queued", ticket=1,
                              priority=request.priority, queued_at=now)
                s.add(chunk)
                s.flush()
                chunks.append(chunk.id)
                for i, (t, path) in enumerate(frames[start:start + request.chunk], start):
                    s.add(Frame(job_id=job_id, chunk_id=chunk.id, index=i,
                                time_code=None if math.isnan(t) else t,
                                path=path, state="queued"))
            claims.claim(s, job_id, paths)
            self.db.log(s, "submitted", f"job {job_id} submitted: {len(frames)} frames in "
                        f"{len(chunks)} chunks, priority {request.priority}", job_id, source="api")
        self._put([(chunk_id, 1, request.priority) for chunk_id in chunks])

    # --- control ---------------------------------------------------------------
    def pause(self, job_id: str) -> str:
        with self.db.session() as s:
            job = self._lock(s, job_id, ("queued", "running"), "pause")
            job.state = "paused"
            s.execute(update(Chunk).where(Chunk.job_id == job_id,
                                          Chunk.state.in_(("queued", "leased")))
                      .values(state="paused"))
            self.db.log(s, "paused", f"job {job_id} paused", job_id, source="api")
        return "paused"

    def resume(self, job_id: str) -> str:
        with self.db.session() as s:
            job = self._lock(s, job_id, ("paused",), "resume")
            job.state = "running" if job.started_at else "queued"
            hints = self._requeue(s, job, ("paused",), reset_attempts=False)
            self.db.log(s, "resumed", f"job {job_id} resumed", job_id, source="api")
        self._put(hints)
        return job.state

    def cancel(self, job_id: str) -> str:
        with self.db.session() as s:
            job = self._lock(s, job_id, ("queued", "running", "paused"), "cancel")
            job.state, job.finished_at = "canceled", time.time()
            # Tokens are revoked: the frame in flight can never be renamed into place (its
            # holder aborts it within a second), so the outputs are free at once.
            s.execute(update(Chunk).where(Chunk.job_id == job_id,
                                          Chunk.state.in_(("queued", "leased", "paused")))
                      .values(state="canceled", lease_token=None, lease_expires=None))
            s.execute(update(Frame).where(Frame.job_id == job_id, Frame.state != "done")
                      .values(state="canceled"))
            claims.release(s, job_id)
            self.db.log(s, "canceled", f"job {job_id} canceled", job_id, source="api")
        return "canceled"

    def retry(self, job_id: str) -> str:
        """Re-run the failed or canceled part of a job (done frames are kept)."""
        with self.db.session() as s:
            job = self._lock(s, job_id, ("failed", "canceled"), "retry")
            claims.claim(s, job_id, s.scalars(select(Frame.path).where(
                Frame.job_id == job_id, Frame.state != "done")).all())
            job.state = "running" if job.started_at else "queued"
            job.error, job.finished_at = None, None
            hints = self._requeue(s, job, ("failed", "canceled"), reset_attempts=True)
            self.db.log(s, "retried", f"job {job_id} retried", job_id, source="api")
        self._put(hints)
        return job.state

    def set_priority(self, job_id: str, priority: int) -> int:
        if not -MAX_PRIORITY <= int(priority) <= MAX_PRIORITY:
            raise JobSpecError(f"priority {priority} not in -{MAX_PRIORITY}..{MAX_PRIORITY}")
        with self.db.session() as s:
            job = self._lock(s, job_id, None, "reprioritise")
            job.priority = int(priority)
            s.execute(update(Chunk).where(Chunk.job_id == job_id).values(priority=job.priority))
            hints = self._requeue(s, job, ("queued",), reset_attempts=False)
            self.db.log(s, "priority", f"job {job_id} priority {priority}", job_id, source="api")
        self._put(hints)
        return job.priority

    # --- helpers ---------------------------------------------------------------
    def _lock(self, s, job_id: str, allowed, verb: str) -> Job:
        job = self.db.lock_job(s, job_id)
        if job is None:
            raise JobNotFound(job_id)
        if allowed is not None and job.state not in allowed:
            raise InvalidTransition(f"cannot {verb} job {job_id}: it is {job.state}")
        if allowed is None and job.state in FINAL_JOB_STATES:
            raise InvalidTransition(f"cannot {verb} job {job_id}: it is {job.state}")
        return job

    def _requeue(self, s, job: Job, states, reset_attempts: bool) -> list[tuple[int, int, int]]:
        """Chunks of ``job`` in ``states`` → queued with a fresh ticket (old hints go stale);
        their unfinished frames → queued. Returns the hints to put after commit."""
        now, hints = time.time(), []
        for chunk in s.scalars(select(Chunk).where(Chunk.job_id == job.id,
                                                   Chunk.state.in_(states))):
            chunk.state, chunk.ticket, chunk.queued_at = "queued", chunk.ticket + 1, now
            chunk.lease_token = chunk.lease_expires = chunk.worker_id = None
            chunk.error = None
            if reset_attempts:
                chunk.attempts = 0
            hints.append((chunk.id, chunk.ticket, job.priority))
            s.execute(update(Frame).where(Frame.chunk_id == chunk.id, Frame.state != "done")
                      .values(state="queued"))
        return hints

    def _put(self, hints) -> None:
        try:
            for chunk_id, ticket, priority in hints:
                self.queue.put(chunk_id, ticket, priority)
        except Exception as e:  # committed: reconcile re-enqueues queued chunks
            log.warning("queue unavailable (%s): %d chunk hints will be re-queued by "
                        "reconcile", e, len(hints))


def _database_failure(e: DBAPIError) -> Exception:
    """What a failed submission transaction means for the client. A commit that failed is
    rolled back (SQLite and PostgreSQL), so disk full means no job; only a connection lost
    mid-commit leaves the outcome unknown."""
    text = str(e.orig).lower()
    if storage_code(e.orig) == "ENOSPC" or "disk is full" in text or "disk full" in text \
            or "could not extend file" in text or getattr(e.orig, "sqlstate", None) == "53100":
        return StorageFull("cannot store the job: the state database's disk is full; no job "
                           "was created (free space, then submit again)")
    if e.connection_invalidated:
        return StateUnavailable("the state database connection was lost while storing the "
                                "job: it may exist; submit again with the same "
                                "Idempotency-Key to get it rather than a second one")
    return StateUnavailable(f"the state database refused the job ({_first_line(e.orig)}); "
                            "no job was created")


def _first_line(e) -> str:
    return (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
