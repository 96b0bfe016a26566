"""Read-only queries that turn table rows into the plain dicts the API and CLI show.

Progress is derived from frame rows (never stored twice), so two workers finishing frames
at once cannot make a counter drift. Frames no claim has taken yet have no row: they are
shown from the job's frame spec (``recording.stored_frames``) in the job's waiting state,
and a job's frames are read a page at a time (``offset``, ``limit``).
"""

from __future__ import annotations

import json
import re
import time

from sqlalchemy import func, select

from . import recording
from .db import Chunk, Database, Event, Frame, Job, Worker
from .errors import JobNotFound
from .scheduling import unhanded_chunks, waiting_work
from .validation import printable

FRAMES_PAGE = 1000       # frames per page of GET /api/jobs/{id} (and /frames) by default
MAX_FRAMES_PAGE = 10_000
# What a frame or chunk no claim has made yet is, by its job's state.
_UNMADE = {"queued": "queued", "running": "queued", "paused": "queued", "done": "done",
           "failed": "failed", "canceled": "canceled"}

# Job ids are 12 hex digits (jobs.py): anything else cannot name a job, and is never sent
# to the database (PostgreSQL refuses NUL bytes; an id is not a place for a surrogate).
JOB_ID = re.compile(r"[0-9a-f]{12}")


def check_job_id(job_id: str) -> str:
    if not JOB_ID.fullmatch(job_id or ""):
        raise JobNotFound(job_id)
    return job_id


def list_jobs(db: Database, state: str | None = None, limit: int = 200) -> list[dict]:
    with db.read() as s:
        q = select(Job).order_by(Job.created_at.desc()).limit(limit)
        if state:
            q = q.where(Job.state == state)
        jobs = s.scalars(q).all()
        counts = _frame_counts(s, [j.id for j in jobs])
        return printable([_summary(j, counts.get(j.id, {})) for j in jobs])


def get_job(db: Database, job_id: str, with_frames: bool = True, offset: int = 0,
            limit: int = FRAMES_PAGE) -> dict:
    check_job_id(job_id)
    with db.read() as s:
        job = s.get(Job, job_id)
        if job is None:
            raise JobNotFound(job_id)
        out = _summary(job, _frame_counts(s, [job_id]).get(job_id, {}))
        out["options"] = json.loads(job.options_json)
        out["chunks"] = _chunk_counts(s, job)
        if with_frames:
            out["frames"] = _frames(s, job, offset, limit)
            out["frames_offset"], out["frames_limit"] = offset, limit
        return printable(out)


def get_frames(db: Database, job_id: str, offset: int = 0, limit: int = FRAMES_PAGE
               ) -> list[dict]:
    check_job_id(job_id)
    with db.read() as s:
        job = s.get(Job, job_id)
        if job is None:
            raise JobNotFound(job_id)
        return printable(_frames(s, job, offset, limit))


def get_frame(db: Database, job_id: str, index: int) -> dict | None:
    check_job_id(job_id)
    with db.read() as s:
        f = s.scalars(select(Frame).where(Frame.job_id == job_id, Frame.index == index)).first()
        return _frame(f) if f is not None else None


def list_workers(db: Database, stale_after_s: float = 30.0) -> list[dict]:
    now = time.time()
    with db.read() as s:
        rows = s.scalars(select(Worker).order_by(Worker.started_at)).all()
        out = []
        for w in rows:
            state = w.state if now - w.last_seen <= stale_after_s else "offline"
            out.append({"id": w.id, "host": w.host, "pid": w.pid, "render_pid": w.render_pid,
                        "state": state, "chunk_id": w.chunk_id,
                        "frames_rendered": w.frames_rendered, "last_seen": w.last_seen,
                        "started_at": w.started_at})
        return printable(out)


def events(db: Database, job_id: str | None = None, after_id: int = 0,
           tail: int | None = None) -> list[dict]:
    """Events newer than ``after_id`` (oldest first); ``tail`` keeps only the last N."""
    with db.read() as s:
        q = select(Event).where(Event.id > after_id)
        if job_id:
            q = q.where(Event.job_id == job_id)
        if tail:
            rows = list(reversed(s.scalars(q.order_by(Event.id.desc()).limit(tail)).all()))
        else:
            rows = s.scalars(q.order_by(Event.id).limit(1000)).all()
        return printable([{"id": e.id, "ts": e.ts, "job_id": e.job_id, "kind": e.kind,
                           "level": e.level, "source": e.source, "message": e.message}
                          for e in rows])


def last_event_id(db: Database) -> int:
    with db.read() as s:
        return s.scalar(select(func.max(Event.id))) or 0


def _frame_counts(s, job_ids: list[str]) -> dict[str, dict[str, int]]:
    if not job_ids:
        return {}
    rows = s.execute(select(Frame.job_id, Frame.state, func.count())
                     .where(Frame.job_id.in_(job_ids))
                     .group_by(Frame.job_id, Frame.state)).all()
    out: dict[str, dict[str, int]] = {}
    for job_id, state, n in rows:
        out.setdefault(job_id, {})[state] = n
    return out


def _chunk_counts(s, job: Job) -> dict[str, int]:
    rows = s.execute(select(Chunk.state, func.count()).where(Chunk.job_id == job.id)
                     .group_by(Chunk.state)).all()
    counts = {state: n for state, n in rows}
    unmade = unhanded_chunks(job)
    if unmade:
        state = _UNMADE[job.state]
        counts[state] = counts.get(state, 0) + unmade
    return counts


def _summary(job: Job, counts: dict[str, int]) -> dict:
    done = counts.get("done", 0)
    total = job.frame_count or 1
    return {"id": job.id, "name": job.name, "state": job.state, "priority": job.priority,
            "usd_path": job.usd_path, "output_pattern": job.output_pattern,
            "frame_spec": job.frame_spec, "chunk_size": job.chunk_size,
            "frames_total": job.frame_count, "frames_done": done,
            "frames_rendering": counts.get("rendering", 0),
            "frames_failed": counts.get("failed", 0),
            "progress": round(100.0 * done / total, 1), "error": job.error,
            "created_at": job.created_at, "started_at": job.started_at,
            "finished_at": job.finished_at}


def _frames(s, job: Job, offset: int, limit: int) -> list[dict]:
    """Frames [offset, offset + limit) of the job: their rows, and for frames no claim
    has taken yet, what the frame spec says they are."""
    stop = min(job.frame_count, offset + limit)
    rows = {f.index: _frame(f) for f in s.scalars(
        select(Frame).where(Frame.job_id == job.id, Frame.index >= offset,
                            Frame.index < stop).order_by(Frame.index))}
    if job.next_index is None or len(rows) == max(0, stop - offset):  # all rows made
        return [rows[i] for i in sorted(rows)]
    frames = recording.stored_frames(job.id, job.options_json)
    state = _UNMADE[job.state]
    return [rows.get(i) or _unmade(i, frames, state) for i in range(offset, stop)]


def _unmade(index: int, frames, state: str) -> dict:
    return {"index": index, "time_code": frames.time_code(index), "path": frames.path(index),
            "state": state, "attempts": 0, "skipped": False, "wall_ms": None, "worker": None,
            "started_at": None, "finished_at": None, "warnings": [], "tiles_done": None,
            "tiles_total": None}


def _frame(f: Frame) -> dict:
    return {"index": f.index, "time_code": f.time_code, "path": f.path, "state": f.state,
            "attempts": f.attempts, "skipped": f.skipped, "wall_ms": f.wall_ms,
            "worker": f.worker_id, "started_at": f.started_at, "finished_at": f.finished_at,
            "warnings": json.loads(f.warnings_json) if f.warnings_json else [],
            "tiles_done": f.tiles_done, "tiles_total": f.tiles_total}


def queue_progress(db: Database) -> tuple[int, float | None]:
    """(jobs with work waiting for a worker, when the service last made progress on any
    of it: a claim, a finished frame, a tile of a frame in flight — or when work last
    arrived: the newest waiting job's submission, a chunk re-queued). Indexed reads."""
    with db.read() as s:
        live = select(func.count(), func.max(Job.created_at)).where(
            Job.state.in_(("queued", "running")), waiting_work())
        waiting, newest = s.execute(live).one()
        marks = [newest, s.scalar(select(func.max(Chunk.started_at))),
                 s.scalar(select(func.max(Frame.finished_at))),
                 s.scalar(select(func.max(Frame.progress_at))),
                 s.scalar(select(func.max(Chunk.queued_at)))]
    return waiting, max((m for m in marks if m is not None), default=None)
