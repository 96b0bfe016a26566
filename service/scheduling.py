"""The scheduling rules, in one place: which chunk a claim takes, how many hints a job
holds, when a job is hinted again, and what counts as waiting work.

Who uses it: ``jobs.Jobs`` (hints at submit, resume, retry, priority), ``leases.Leases``
(claim, reconcile) and ``views`` (counts, the stall check of ``/healthz``). A job's frames
are a spec until a claim takes the next ``chunk_size`` of them: that claim makes their
chunk and frame rows (:func:`next_chunk`). Priority comes from the queue (higher first);
fairness from the hints: a job holds at most ``HINT_WINDOW`` of them and each claim puts
one back at the end of its priority, so jobs of equal priority take turns chunk by chunk.
"""

from __future__ import annotations

import math

from sqlalchemy import exists, func, insert, or_, select

from . import recording
from .db import Chunk, Frame, Job

HINT_WINDOW = 4     # hints a job holds in the queue (each claim puts one back)
REHINT_S = 10.0     # a live job with work and no claim for this long is hinted again,
MAX_REHINT_DOUBLINGS = 8  # then after 2×, 4×, … (at most 256×) that long


def unhanded_chunks(job: Job) -> int:
    """Chunks of the job's frame spec that no claim has made yet."""
    start = job.frame_count if job.next_index is None else job.next_index
    return math.ceil(max(0, job.frame_count - start) / job.chunk_size)


def queued_chunks(s, job: Job) -> int:
    return s.scalar(select(func.count()).select_from(Chunk)
                    .where(Chunk.job_id == job.id, Chunk.state == "queued"))


def hint_window(s, job: Job) -> int:
    """How many hints the job should hold: its waiting chunks, at most HINT_WINDOW."""
    return min(HINT_WINDOW, queued_chunks(s, job) + unhanded_chunks(job))


def has_work(s, job: Job) -> bool:
    return bool(unhanded_chunks(job)) or queued_chunks(s, job) > 0


def waiting_work():
    """SQL: the job has frames no claim took yet, or a chunk waiting in the queue."""
    return or_(func.coalesce(Job.next_index, Job.frame_count) < Job.frame_count,
               exists(select(Chunk.id).where(Chunk.job_id == Job.id, Chunk.state == "queued")))


def rehint_due(now: float, rehints: int) -> float:
    return now + REHINT_S * 2 ** min(rehints, MAX_REHINT_DOUBLINGS)


def next_chunk(s, job: Job, now: float) -> Chunk | None:
    """A re-queued chunk of the job whose back-off is over, else a new chunk (and its
    frame rows) for the next frames of its spec; None when neither is ready."""
    chunk = s.scalars(select(Chunk).where(
        Chunk.job_id == job.id, Chunk.state == "queued",
        or_(Chunk.not_before.is_(None), Chunk.not_before <= now))
        .order_by(Chunk.index).limit(1)).first()
    if chunk is not None or not unhanded_chunks(job):
        return chunk
    start = job.next_index
    stop = min(start + job.chunk_size, job.frame_count)
    chunk = Chunk(job_id=job.id, index=start // job.chunk_size, state="queued",
                  priority=job.priority, queued_at=job.created_at, attempts=0)
    s.add(chunk)
    s.flush()
    frames = recording.stored_frames(job.id, job.options_json)
    s.execute(insert(Frame), [
        {"job_id": job.id, "chunk_id": chunk.id, "index": i, "state": "queued",
         "time_code": frames.time_code(i), "path": frames.path(i), "attempts": 0,
         "skipped": False} for i in range(start, stop)])
    job.next_index = stop
    return chunk
