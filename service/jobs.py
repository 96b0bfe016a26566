"""Job submission and control (pause, resume, cancel, retry, priority): the API's side.

Who calls it: the HTTP API (``api.py``) and tests. It reads and writes the tables in
``db.py`` and puts chunk hints on the queue *after* the transaction commits, so a worker
never dequeues a chunk it cannot see; a crash in between leaves a queued chunk without a
message, which ``Leases.reconcile`` re-enqueues.
"""

from __future__ import annotations

import json
import math
import time
import uuid
from dataclasses import dataclass

from sqlalchemy import select, update

from . import recording
from .config import ServiceConfig
from .db import FINAL_JOB_STATES, Chunk, Database, Frame, Job
from .errors import InvalidTransition, JobNotFound, JobSpecError
from .paths import confine_input, confine_output_pattern
from .queue import ChunkQueue

MAX_FRAMES = 100_000
MAX_PRIORITY = 1000


@dataclass(frozen=True)
class JobRequest:
    """A validated submission: record options (as the renderer's dataclass) plus scheduling."""

    options: object                  # delegate.record.RecordOptions
    name: str
    chunk: int
    priority: int


class Jobs:
    def __init__(self, config: ServiceConfig, db: Database, queue: ChunkQueue):
        self.config, self.db, self.queue = config, db, queue

    # --- submission ------------------------------------------------------------
    def validate(self, options: dict, *, name: str | None = None, chunk: int | None = None,
                 priority: int = 0) -> JobRequest:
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
        recording.check_settings(opts)
        chunk = self.config.default_chunk if chunk is None else int(chunk)
        if not 1 <= chunk <= MAX_FRAMES:
            raise JobSpecError(f"chunk size {chunk} not in 1..{MAX_FRAMES}")
        if not -MAX_PRIORITY <= int(priority) <= MAX_PRIORITY:
            raise JobSpecError(f"priority {priority} not in -{MAX_PRIORITY}..{MAX_PRIORITY}")
        title = name or f"{data['usd_path'].rsplit('/', 1)[-1]} {opts.frames or 'default'}"
        return JobRequest(opts, title[:200], chunk, int(priority))

    def submit(self, request: JobRequest) -> str:
        frames = recording.expand_frames(request.options)
        if len(frames) > MAX_FRAMES:
            raise JobSpecError(f"{len(frames)} frames: at most {MAX_FRAMES} per job")
        job_id = uuid.uuid4().hex[:12]
        now = time.time()
        opts = request.options
        with self.db.session() as s:
            s.add(Job(id=job_id, name=request.name, state="queued", priority=request.priority,
                      usd_path=opts.usd_path, output_pattern=opts.output_pattern,
                      frame_spec=opts.frames, chunk_size=request.chunk,
                      options_json=json.dumps(recording.options_to_dict(opts)),
                      frame_count=len(frames), created_at=now))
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
            self.db.log(s, "submitted", f"job {job_id} submitted: {len(frames)} frames in "
                        f"{len(chunks)} chunks, priority {request.priority}", job_id, source="api")
        for chunk_id in chunks:
            self.queue.put(chunk_id, 1, request.priority)
        return job_id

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
            # A leased chunk keeps its token: the frame in flight may still report done.
            s.execute(update(Chunk).where(Chunk.job_id == job_id,
                                          Chunk.state.in_(("queued", "leased", "paused")))
                      .values(state="canceled"))
            s.execute(update(Frame).where(Frame.job_id == job_id, Frame.state != "done")
                      .values(state="canceled"))
            self.db.log(s, "canceled", f"job {job_id} canceled", job_id, source="api")
        return "canceled"

    def retry(self, job_id: str) -> str:
        """Re-run the failed or canceled part of a job (done frames are kept)."""
        with self.db.session() as s:
            job = self._lock(s, job_id, ("failed", "canceled"), "retry")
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
        for chunk_id, ticket, priority in hints:
            self.queue.put(chunk_id, ticket, priority)
