"""The HTTP API (FastAPI, OpenAPI at ``/openapi.json``, docs at ``/docs``) and the monitor.

Who builds it: ``server.py`` for ``hdjade serve`` and tests (``create_app``). It reads
through ``views.py`` and changes state only through ``jobs.Jobs``. When a token is
configured every ``/api`` route needs ``Authorization: Bearer <token>`` (or ``?token=`` for
``<img>`` and ``EventSource``, which cannot set headers); ``/healthz`` stays open.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import logging
from pathlib import Path

from fastapi import APIRouter, Depends, FastAPI, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, JSONResponse, StreamingResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy import text

from . import views
from .config import ServiceConfig
from .db import Database
from .errors import JobNotFound, ServiceError, Unauthorized
from .jobs import Jobs
from .queue import ChunkQueue
from .schemas import (EventInfo, FrameInfo, Health, JobCreated, JobDetail, JobSubmit,
                      JobSummary, PriorityChange, StateChange, WorkerInfo)
from .thumbnails import thumbnail

log = logging.getLogger(__name__)
MONITOR_DIR = Path(__file__).with_name("monitor")
SSE_POLL_S = 0.5
SSE_KEEPALIVE_S = 15.0


def create_app(config: ServiceConfig, db: Database, queue: ChunkQueue) -> FastAPI:
    jobs = Jobs(config, db, queue)
    app = FastAPI(title="hdJade render service", version="1",
                  description="Batch rendering of USD shots with hdJade: jobs, chunks, "
                              "frames, workers, logs and live events.")
    app.state.config, app.state.db, app.state.jobs = config, db, jobs

    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, exc: ServiceError):
        return JSONResponse({"detail": str(exc)}, status_code=exc.status)

    @app.get("/healthz", response_model=Health, tags=["service"])
    def healthz():
        try:
            with db.read() as s:
                s.execute(text("SELECT 1"))
            alive = sum(w["state"] != "offline" for w in views.list_workers(db, _stale(config)))
            return Health(ok=True, workers=alive, queue=queue.size())
        except Exception as e:  # not ready: the database or the queue is unreachable
            log.warning("health check failed: %s", e)
            return JSONResponse({"ok": False, "detail": str(e)}, status_code=503)

    app.include_router(_api_router(config, db, jobs), prefix="/api",
                       dependencies=[Depends(_auth(config))])

    @app.get("/", include_in_schema=False)
    def monitor_page():
        return FileResponse(MONITOR_DIR / "index.html")

    app.mount("/monitor", StaticFiles(directory=MONITOR_DIR), name="monitor")
    return app


def _api_router(config: ServiceConfig, db: Database, jobs: Jobs) -> APIRouter:
    r = APIRouter(tags=["jobs"])

    @r.post("/jobs", response_model=JobCreated, status_code=201)
    def submit(body: JobSubmit):
        request = jobs.validate(body.record_options(), name=body.name, chunk=body.chunk,
                                priority=body.priority)
        job_id = jobs.submit(request)
        job = views.get_job(db, job_id, with_frames=False)
        return JobCreated(id=job_id, state=job["state"], frames_total=job["frames_total"])

    @r.get("/jobs", response_model=list[JobSummary])
    def list_jobs(state: str | None = None, limit: int = Query(200, ge=1, le=5000)):
        return views.list_jobs(db, state, limit)

    @r.get("/jobs/{job_id}", response_model=JobDetail)
    def get_job(job_id: str, frames: bool = True):
        return views.get_job(db, job_id, with_frames=frames)

    @r.get("/jobs/{job_id}/frames", response_model=list[FrameInfo])
    def get_frames(job_id: str):
        return views.get_frames(db, job_id)

    @r.get("/jobs/{job_id}/frames/{index}/thumbnail", response_class=FileResponse)
    def get_thumbnail(job_id: str, index: int):
        frame = views.get_frame(db, job_id, index)
        if frame is None or frame["state"] != "done":
            raise JobNotFound(f"{job_id} frame {index} (not rendered)")
        png = thumbnail(frame["path"], config.data_path / "thumbs")
        if png is None:
            raise JobNotFound(f"{job_id} frame {index} (unreadable EXR)")
        return FileResponse(png, media_type="image/png")

    for verb in ("pause", "resume", "cancel", "retry"):
        r.add_api_route(f"/jobs/{{job_id}}/{verb}", _control(jobs, verb), methods=["POST"],
                        response_model=StateChange, name=f"{verb}_job")

    @r.put("/jobs/{job_id}/priority", response_model=JobSummary)
    def set_priority(job_id: str, body: PriorityChange):
        jobs.set_priority(job_id, body.priority)
        return views.get_job(db, job_id, with_frames=False)

    @r.get("/jobs/{job_id}/log", response_model=list[EventInfo])
    def job_log(job_id: str, tail: int = Query(100, ge=1, le=5000)):
        views.get_job(db, job_id, with_frames=False)  # 404 for an unknown job
        return views.events(db, job_id, tail=tail)

    @r.get("/log", response_model=list[EventInfo], tags=["service"])
    def service_log(tail: int = Query(100, ge=1, le=5000)):
        return views.events(db, tail=tail)

    @r.get("/workers", response_model=list[WorkerInfo], tags=["service"])
    def workers():
        return views.list_workers(db, _stale(config))

    @r.get("/events", tags=["service"],
           response_description="text/event-stream of event rows (id, kind, data=JSON)")
    async def event_stream(request: Request, job: str | None = None, after: int | None = None):
        """Events after id ``after`` (default: only new ones; 0 = the whole history)."""
        last = request.headers.get("last-event-id")
        last = int(last) if last else after
        if last is None:
            last = await run_in_threadpool(views.last_event_id, db)
        return StreamingResponse(_sse(request, db, job, last), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache"})

    return r


def _control(jobs: Jobs, verb: str):
    method = getattr(jobs, verb)

    def control(job_id: str) -> StateChange:
        return StateChange(id=job_id, state=method(job_id))

    control.__doc__ = f"{verb.title()} a job."
    return control


async def _sse(request: Request, db: Database, job_id: str | None, after: int):
    """Server-sent events: polls the event table (workers are other processes)."""
    idle = 0.0
    while not await request.is_disconnected():
        rows = await run_in_threadpool(views.events, db, job_id, after)
        for e in rows:
            after = e["id"]
            yield f"id: {e['id']}\nevent: {e['kind']}\ndata: {json.dumps(e)}\n\n"
        idle = 0.0 if rows else idle + SSE_POLL_S
        if idle >= SSE_KEEPALIVE_S:
            idle = 0.0
            yield ": keep-alive\n\n"
        await asyncio.sleep(SSE_POLL_S)


def _auth(config: ServiceConfig):
    def check(request: Request):
        if not config.token:
            return
        header = request.headers.get("authorization", "")
        given = header[7:] if header.lower().startswith("bearer ") else \
            request.query_params.get("token", "")
        if not hmac.compare_digest(given.encode(), config.token.encode()):
            raise Unauthorized("missing or wrong token (Authorization: Bearer <token>)")
    return check


def _stale(config: ServiceConfig) -> float:
    return max(3.0 * config.heartbeat_s, 10.0)
