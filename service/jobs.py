"""Job submission and control (pause, resume, cancel, retry, priority): the API's side.

Who calls it: the HTTP API (``api.py``) and tests. It reads and writes the tables in
``db.py`` and puts job hints on the queue *after* the transaction commits, so a worker
never dequeues a hint for work it cannot see; a crash in between leaves a job without a
hint, which ``Leases.reconcile`` hints again.

A job's size costs nothing up front: its frames stay a frame spec (one job row and one
output claim, whatever the number of frames) and it holds at most a few hints;
chunk and frame rows are made as workers claim them (``scheduling.py``). A submission with an
``Idempotency-Key`` already used returns that job when the body is the same (also when
the two race) and is refused when it differs (:class:`IdempotencyMismatch`).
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

from delegate.limits import MAX_FRAMES

from . import claims, recording
from .config import ServiceConfig
from .db import FINAL_JOB_STATES, Chunk, Database, Frame, Job
from .errors import (
    IdempotencyMismatch,
    InvalidTransition,
    JobNotFound,
    JobSpecError,
    OutputConflict,
    StateUnavailable,
    StorageFull,
    storage_code,
)
from .paths import confine_input, confine_output_pattern
from .queue import ChunkQueue
from .scheduling import HINT_WINDOW, REHINT_S, hint_window
from .validation import MAX_PRIORITY, check_frame_paths, check_options

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JobRequest:
    """A validated submission: record options (as the renderer's dataclass) plus scheduling."""

    options: object                  # delegate.record.RecordOptions
    name: str
    chunk: int
    priority: int
    submit_key: str | None = None    # the client's Idempotency-Key
    submit_hash: str | None = None   # sha256 of the body sent with it


class Jobs:
    def __init__(self, config: ServiceConfig, db: Database, queue: ChunkQueue):
        self.config, self.db, self.queue = config, db, queue

    # --- submission ------------------------------------------------------------
    def validate(self, options: dict, *, name: str | None = None, chunk: int | None = None,
                 priority: int = 0, submit_key: str | None = None,
                 submit_hash: str | None = None) -> JobRequest:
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
        return JobRequest(opts, title[:200], chunk, int(priority), submit_key, submit_hash)

    def policy(self) -> dict:
        """The roots a job is confined to, stored with it for the render server."""
        return {"input_roots": list(self.config.roots("input")),
                "output_roots": list(self.config.roots("output"))}

    def find_submitted(self, submit_key: str | None, submit_hash: str | None = None
                       ) -> str | None:
        """The job an earlier submission with this Idempotency-Key created, if any; the
        same key with another body (``submit_hash``) is an IdempotencyMismatch."""
        if not submit_key:
            return None
        with self.db.read() as s:
            row = s.execute(select(Job.id, Job.submit_hash)
                            .where(Job.submit_key == submit_key)).first()
        if row is None:
            return None
        if submit_hash and row.submit_hash and row.submit_hash != submit_hash:
            raise IdempotencyMismatch(submit_key, row.id)
        return row.id

    def submit_once(self, request: JobRequest) -> str:
        """:meth:`submit`, or the job an earlier request with the same key and body made —
        also when that request is still committing (its claims or its key then refuse this
        one, and the refusal is answered with its job)."""
        earlier = self.find_submitted(request.submit_key, request.submit_hash)
        if earlier is not None:
            return earlier
        try:
            return self.submit(request)
        except OutputConflict:
            earlier = self.find_submitted(request.submit_key, request.submit_hash)
            if earlier is None:
                raise
            return earlier

    def submit(self, request: JobRequest) -> str:
        """Create the job (one row and its output claim, in one transaction), then put its
        first hints. An enqueue failure after the commit is logged, not raised: the job
        exists and ``Leases.reconcile`` hints it again."""
        frames = recording.job_frames(request.options)
        check_frame_paths(frames.longest_paths())
        names = [p.rsplit("/", 1)[-1] for p in frames.paths()]
        unique = set(names)
        if len(unique) != len(names):
            raise JobSpecError(f"output pattern {request.options.output_pattern!r} maps "
                               "several frames to the same file")
        claims.check_disk(frames.folder, names, self.config.roots("output"))
        job_id = uuid.uuid4().hex[:12]
        try:
            self._create(job_id, request, frames, unique)
        except IntegrityError:
            earlier = self.find_submitted(request.submit_key, request.submit_hash)
            if earlier is None:  # the same key, concurrently
                raise
            return earlier
        except DBAPIError as e:
            raise _database_failure(e) from e
        return job_id

    def _create(self, job_id: str, request: JobRequest, frames, names: set[str]) -> None:
        now = time.time()
        opts, total = request.options, len(frames)
        with self.db.session() as s:
            s.add(Job(id=job_id, name=request.name, state="queued", priority=request.priority,
                      usd_path=opts.usd_path, output_pattern=opts.output_pattern,
                      frame_spec=opts.frames, chunk_size=request.chunk,
                      options_json=json.dumps(recording.options_to_dict(opts)),
                      frame_count=total, created_at=now, submit_key=request.submit_key,
                      submit_hash=request.submit_hash, policy_json=json.dumps(self.policy()),
                      next_index=0, hint_ticket=1, hint_due=now + REHINT_S, rehints=0))
            s.flush()
            claims.claim(self.db, s, job_id, frames, names)
            chunks = math.ceil(total / request.chunk)
            self.db.log(s, "submitted", f"job {job_id} submitted: {total} frames in "
                        f"{chunks} chunks, priority {request.priority}", job_id, source="api")
        self._put(job_id, 1, request.priority, min(HINT_WINDOW, chunks))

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
        self._put(*hints)
        return job.state

    def cancel(self, job_id: str) -> str:
        with self.db.session() as s:
            job = self._lock(s, job_id, ("queued", "running", "paused"), "cancel")
            job.state, job.finished_at = "canceled", time.time()
            # Tokens are revoked: the frame in flight can never be renamed into place (its
            # holder kills its render server within a poll), so the outputs are free at once.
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
            claims.claim(self.db, s, job_id, recording.stored_frames(job.id, job.options_json))
            job.state = "running" if job.started_at else "queued"
            job.error, job.finished_at = None, None
            hints = self._requeue(s, job, ("failed", "canceled"), reset_attempts=True)
            self.db.log(s, "retried", f"job {job_id} retried", job_id, source="api")
        self._put(*hints)
        return job.state

    def set_priority(self, job_id: str, priority: int) -> int:
        if not -MAX_PRIORITY <= int(priority) <= MAX_PRIORITY:
            raise JobSpecError(f"priority {priority} not in -{MAX_PRIORITY}..{MAX_PRIORITY}")
        with self.db.session() as s:
            job = self._lock(s, job_id, None, "reprioritise")
            job.priority = int(priority)
            s.execute(update(Chunk).where(Chunk.job_id == job_id).values(priority=job.priority))
            hints = self._requeue(s, job, ("queued",), reset_attempts=False) \
                if job.state != "paused" else (job_id, 0, 0, 0)
            self.db.log(s, "priority", f"job {job_id} priority {priority}", job_id, source="api")
        self._put(*hints)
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

    def _requeue(self, s, job: Job, states, reset_attempts: bool) -> tuple[str, int, int, int]:
        """Chunks of ``job`` in ``states`` → queued (their unfinished frames too) and a new
        hint epoch: earlier hints go stale. Returns the hints to put after commit."""
        for chunk in s.scalars(select(Chunk).where(Chunk.job_id == job.id,
                                                   Chunk.state.in_(states))):
            chunk.state, chunk.queued_at = "queued", time.time()
            chunk.lease_token = chunk.lease_expires = chunk.worker_id = None
            chunk.error = chunk.not_before = None
            if reset_attempts:
                chunk.attempts = 0
            s.execute(update(Frame).where(Frame.chunk_id == chunk.id, Frame.state != "done")
                      .values(state="queued"))
        job.hint_ticket = (job.hint_ticket or 0) + 1
        job.hint_due, job.rehints = time.time() + REHINT_S, 0
        return job.id, job.hint_ticket, job.priority, hint_window(s, job)

    def _put(self, job_id: str, ticket: int, priority: int, count: int) -> None:
        try:
            for _ in range(count):
                self.queue.put(job_id, ticket, priority)
        except Exception as e:  # noqa: BLE001 - committed: reconcile hints the job again
            log.warning("queue unavailable (%s): job %s will be hinted by reconcile", e, job_id)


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
