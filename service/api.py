"""The HTTP API (FastAPI, OpenAPI at ``/openapi.json``, a reference page at ``/docs``) and
the monitor. Built by ``server.py`` (``create_app``); it reads through ``views.py`` and
changes state only through ``jobs.Jobs``. With a token every ``/api`` route needs it; no
request can take it down or answer a bare 500.
The token and request handling: docs/service.md § service/api.py.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Literal

from fastapi import APIRouter, Depends, FastAPI, Header, Query, Request
from fastapi import Path as PathParam
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.responses import (
    FileResponse,
    HTMLResponse,
    JSONResponse,
    StreamingResponse,
)
from fastapi.staticfiles import StaticFiles
from sqlalchemy import text

from delegate.limits import MAX_FRAMES

from . import views
from .api_page import api_page
from .auth import first_load, require_token
from .config import ServiceConfig
from .db import JOB_STATES, Database
from .errors import JobNotFound, RequestRejected, ServiceError
from .health import health as service_health
from .http import Guard
from .jobs import Jobs
from .paths import inside
from .queue import ChunkQueue
from .schemas import (
    EventInfo,
    FrameInfo,
    Health,
    JobCreated,
    JobDetail,
    JobSubmit,
    JobSummary,
    PriorityChange,
    StateChange,
    WorkerInfo,
)
from .thumbnails import thumbnail
from .validation import printable
from .verbs import CONTROL_VERBS

log = logging.getLogger(__name__)
MONITOR_DIR = Path(__file__).with_name("monitor")
SSE_POLL_S = 0.5
SSE_KEEPALIVE_S = 15.0
MAX_EVENT_ID = 2**31 - 1  # events.id is a 32-bit integer on PostgreSQL
IDEMPOTENCY_KEY = r"^[A-Za-z0-9_.:-]{8,64}$"


def create_app(config: ServiceConfig, db: Database, queue: ChunkQueue) -> FastAPI:
    jobs = Jobs(config, db, queue)
    app = FastAPI(title="hdJade render service", version="1", docs_url=None, redoc_url=None,
                  description="Batch rendering of USD shots with hdJade: jobs, chunks, "
                              "frames, workers, logs and live events.")
    app.state.config, app.state.db, app.state.jobs = config, db, jobs
    app.add_middleware(Guard, config=config)

    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, exc: ServiceError):
        return JSONResponse({"detail": str(exc)}, status_code=exc.status)

    @app.exception_handler(RequestValidationError)
    async def _invalid_request(_request: Request, exc: RequestValidationError):
        return JSONResponse({"detail": _one_line(exc.errors())}, status_code=422)

    @app.exception_handler(Exception)
    async def _bug(_request: Request, exc: Exception):
        log.error("unexpected error answering a request", exc_info=exc)
        return JSONResponse({"detail": f"internal error ({type(exc).__name__}); see the "
                                       "service log"}, status_code=500)

    @app.get("/healthz", response_model=Health, tags=["service"],
             responses={503: {"description": "degraded (database, queue or disk space) or "
                                             "stalled (work waits, nothing progresses)"}})
    def healthz():
        try:
            with db.read() as s:
                s.execute(text("SELECT 1"))
            alive = sum(w["state"] != "offline" for w in views.list_workers(db, _stale(config)))
            size = queue.size()
            waiting, progress_at = views.queue_progress(db)
        except Exception as e:  # noqa: BLE001 - not ready: the database or queue is unreachable
            log.warning("health check failed: %s", e)
            return JSONResponse({"ok": False, "status": "down", "detail": str(e)},
                                status_code=503)
        health = service_health(config, alive, size, waiting, progress_at)
        return JSONResponse(health.model_dump(), status_code=200 if health.ok else 503)

    app.include_router(_api_router(config, db, jobs), prefix="/api",
                       dependencies=[Depends(require_token(config))])

    @app.get("/", include_in_schema=False)
    def monitor_page(request: Request):
        given = request.query_params.get("token")
        if given is None:
            return FileResponse(MONITOR_DIR / "index.html")
        return first_load(config, given)                # the token leaves the URL at once

    @app.get("/docs", include_in_schema=False, response_class=HTMLResponse)
    def docs_page():
        return HTMLResponse(api_page(app.openapi()))

    app.mount("/monitor", StaticFiles(directory=MONITOR_DIR), name="monitor")
    return app


def _api_router(config: ServiceConfig, db: Database, jobs: Jobs) -> APIRouter:
    r = APIRouter(tags=["jobs"])

    @r.post("/jobs", response_model=JobCreated, status_code=201,
            responses={409: {"description": "an output file is taken"},
                       422: {"description": "invalid job, or an Idempotency-Key already "
                                            "used with another body"},
                       503: {"description": "database failed mid-commit: the job may exist"},
                       507: {"description": "database disk full: no job was created"}})
    def submit(body: JobSubmit, idempotency_key: str | None = Header(
            None, pattern=IDEMPOTENCY_KEY, description="a retry with the same key and body "
            "gets the very answer of the first request (201 and the same body) instead of a "
            "second job; the same key with another body is a 422")):
        digest = body_hash(body)
        job_id = jobs.find_submitted(idempotency_key, digest)
        if job_id is None:
            request = jobs.validate(body.record_options(), name=body.name, chunk=body.chunk,
                                    priority=body.priority, submit_key=idempotency_key,
                                    submit_hash=digest)
            job_id = jobs.submit_once(request)
        total = views.get_job(db, job_id, with_frames=False)["frames_total"]
        return JobCreated(id=job_id, state="queued", frames_total=total)

    @r.get("/jobs", response_model=list[JobSummary])
    def list_jobs(state: Literal[JOB_STATES] | None = None,
                  limit: int = Query(200, ge=1, le=5000)):
        return views.list_jobs(db, state, limit)

    @r.get("/jobs/{job_id}", response_model=JobDetail)
    def get_job(job_id: str, frames: bool = True, offset: int = Query(0, ge=0, lt=MAX_FRAMES),
                limit: int = Query(views.FRAMES_PAGE, ge=1, le=views.MAX_FRAMES_PAGE)):
        """The job, its chunk counts and one page of its frames (``offset``, ``limit``)."""
        return views.get_job(db, job_id, with_frames=frames, offset=offset, limit=limit)

    @r.get("/jobs/{job_id}/frames", response_model=list[FrameInfo])
    def get_frames(job_id: str, offset: int = Query(0, ge=0, lt=MAX_FRAMES),
                   limit: int = Query(views.FRAMES_PAGE, ge=1, le=views.MAX_FRAMES_PAGE)):
        return views.get_frames(db, job_id, offset, limit)

    @r.get("/jobs/{job_id}/frames/{index}/thumbnail", response_class=FileResponse)
    def get_thumbnail(job_id: str, index: int = PathParam(ge=0, lt=MAX_FRAMES)):
        frame = views.get_frame(db, job_id, index)
        if frame is None or frame["state"] != "done":
            raise JobNotFound(f"{job_id} frame {index} (not rendered)")
        if os.path.islink(frame["path"]) or not inside(frame["path"], config.roots("output")):
            raise JobNotFound(f"{job_id} frame {index} (moved out of the output roots)")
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
    async def event_stream(request: Request, job: str | None = Query(None, max_length=64),
                           after: int | None = Query(None, ge=0, le=MAX_EVENT_ID)):
        """Events after id ``after`` (default: only new ones; 0 = the whole history)."""
        if job is not None:
            views.check_job_id(job)
        last = _last_event_id(request.headers.get("last-event-id"))
        last = after if last is None else last
        if last is None:
            last = await run_in_threadpool(views.last_event_id, db)
        return StreamingResponse(_sse(request, db, job, last), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache"})

    return r


def body_hash(body: JobSubmit) -> str:
    """What an Idempotency-Key is bound to: the submission as parsed (key order and
    spacing of the JSON do not matter)."""
    canonical = json.dumps(body.model_dump(mode="json", exclude_unset=True), sort_keys=True)
    return hashlib.sha256(canonical.encode("utf-8", "surrogatepass")).hexdigest()


def _one_line(errors) -> str:
    """Pydantic's errors → ``field: message; field: message`` (never the input itself,
    which may be megabytes or not encodable)."""
    parts = []
    for e in errors[:5]:  # loc: ("body", field, …); union members add tags like "dict[…]"
        loc = ".".join(str(x) for x in e.get("loc", ())[1:]
                       if isinstance(x, int) or "[" not in str(x)) or "body"
        msg = str(e.get("msg", "invalid")).removeprefix("Value error, ")
        parts.append(f"{loc}: {msg}")
    more = f" (and {len(errors) - 5} more)" if len(errors) > 5 else ""
    return printable("; ".join(parts) + more)


def _last_event_id(value: str | None) -> int | None:
    if value is None or value == "":
        return None
    if not (value.isascii() and value.isdigit() and int(value) <= MAX_EVENT_ID):
        raise RequestRejected(f"Last-Event-ID {value[:20]!r} is not an event id", 400)
    return int(value)


def _control(jobs: Jobs, verb: str):
    method = getattr(jobs, verb)

    def control(job_id: str) -> StateChange:
        return StateChange(id=job_id, state=method(job_id))

    text = CONTROL_VERBS[verb]
    control.__doc__ = text[0].upper() + text[1:] + "."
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


def _stale(config: ServiceConfig) -> float:
    return max(3.0 * config.heartbeat_s, 10.0)
