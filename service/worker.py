"""A worker process: takes chunk hints from the queue, leases chunks and renders their frames
through its warm render server.

Who runs it: ``hdjade worker`` (other machines) or ``hdjade serve`` (local workers, as
``python -m service worker``). The main thread runs the loop and owns the render server; a
pulse thread renews the current lease and the worker row every ``heartbeat_s``. Every error
of a chunk maps to one outcome (``errors.outcome_of``) and the loop itself never dies: an
unexpected error is logged and the loop backs off and continues.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
import uuid

from sqlalchemy import update

from . import recording
from .config import ServiceConfig
from .db import Database, Worker as WorkerRow
from .errors import ChunkStopped, Outcome, RenderServerCrashed, outcome_of
from .leases import ChunkPlan, FramePlan, Lease, Leases
from .queue import ChunkMessage, ChunkQueue
from .render_server import DEFAULT_FACTORY, RenderServer

log = logging.getLogger(__name__)
RECONCILE_EVERY_S = 10.0
IDLE_WAIT_S = 0.25  # an idle worker notices a stop request this fast (Redis: its read timeout)


class Worker:
    def __init__(self, config: ServiceConfig, factory: str = DEFAULT_FACTORY,
                 worker_id: str | None = None):
        self.config = config
        self.id = worker_id or f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:4]}"
        self.db = Database(config.resolved_db_url).create_all()
        self.queue = ChunkQueue(config.resolved_queue_url, config.queue_name)
        self.queue.bind(self.handle)
        self.leases = Leases(self.db, self.queue, self.id, config.lease_s, config.max_attempts)
        self.server = RenderServer(factory)
        self.stop_event = threading.Event()
        self._lease: Lease | None = None
        self._render_pid: int | None = None
        self._rendered = 0
        self._pulse = threading.Thread(target=self._pulse_loop, name="hdjade-pulse",
                                       daemon=True)
        self._next_reap = self._next_reconcile = 0.0

    # --- loop ------------------------------------------------------------------
    def run(self) -> None:
        self._publish("idle")
        self._pulse.start()
        try:
            self.server.start()
            self._render_pid = self.server.pid
            self._publish("idle")
        except OSError:
            log.exception("worker %s: cannot start its render server yet", self.id)
        backoff = 0.5
        try:
            while not self.stop_event.is_set():
                try:
                    self._housekeeping()
                    self.queue.run_next(timeout=IDLE_WAIT_S, poll=self.config.poll_s)
                    backoff = 0.5
                except Exception:  # database or queue down: log, back off, keep going
                    log.exception("worker %s: loop error; retrying in %.1f s", self.id, backoff)
                    self.stop_event.wait(backoff)
                    backoff = min(backoff * 2, 30.0)
        finally:
            self.server.close()
            self._publish("offline")
            self.queue.close()
            self.db.dispose()

    def request_stop(self, *_args) -> None:
        self.stop_event.set()

    def handle(self, msg: ChunkMessage) -> None:
        """Queue task body: never raises."""
        try:
            plan = self.leases.claim(msg)
        except Exception:
            log.exception("worker %s: cannot claim chunk %s", self.id, msg.chunk_id)
            return
        if plan is None:
            log.debug("stale hint for chunk %s ticket %s dropped", msg.chunk_id, msg.ticket)
            return
        self._lease = plan.lease
        self._publish("busy")
        try:
            self._render_chunk(plan)
            self.leases.complete(plan.lease)
        except Exception as exc:
            self._settle(plan, exc)
        finally:
            self._lease = None
            self._publish("idle")

    # --- one chunk -------------------------------------------------------------
    def _render_chunk(self, plan: ChunkPlan) -> None:
        lease, opts = plan.lease, plan.options
        recording.remove_stale_temp_files([f.path for f in plan.frames])
        size = self.server.prepare(opts)
        if self.server.pid != self._render_pid:  # a new render server: show its pid
            self._render_pid = self.server.pid
            self._publish("busy")
        finished = None  # (frame, stats): rendered, recorded with the next frame's start
        try:
            for k, frame in enumerate(plan.frames):
                if self.stop_event.is_set():
                    raise ChunkStopped(f"worker {self.id} shutting down")
                if self._already_done(frame, size, opts["aovs"]):
                    if frame.state != "done":
                        self.leases.frame_done(lease, frame, None, skipped=True)
                    continue
                os.makedirs(os.path.dirname(frame.path) or ".", exist_ok=True)
                done, finished = finished, None  # advance() commits it even if it raises
                self.leases.advance(lease, *(done or (None, None)), start=frame)
                ahead = plan.frames[k + 1].time_code if k + 1 < len(plan.frames) else None
                finished = (frame, self.server.render(frame.time_code,
                                                      self.config.frame_timeout_s, ahead))
                self._rendered += 1
        except Exception:
            if finished is not None:  # keep the frame that was written before the error
                self._record_quietly(lease, *finished)
            raise
        if finished is not None:
            self.leases.frame_done(lease, *finished)

    def _record_quietly(self, lease: Lease, frame: FramePlan, stats: dict) -> None:
        try:
            self.leases.frame_done(lease, frame, stats)
        except Exception as e:  # fenced out or database down: a resume will find the file
            log.info("frame %s not recorded: %s", frame.index, e)

    def _already_done(self, frame: FramePlan, size, aovs) -> bool:
        """Resume rule: only a frame this job already tried (or finished) may be kept, and
        only if its EXR is valid and newer than the job's first attempt at it."""
        if frame.state != "done" and frame.attempts == 0:
            return False
        return recording.frame_is_done(frame.path, size, aovs, frame.started_at)

    def _settle(self, plan: ChunkPlan, exc: Exception) -> None:
        lease, outcome = plan.lease, outcome_of(exc)
        message = str(exc) or type(exc).__name__
        try:
            if isinstance(exc, RenderServerCrashed):
                recording.remove_stale_temp_files([f.path for f in plan.frames])
                self.server.start()  # a fresh one imports while the chunk waits in the queue
                self._render_pid = self.server.pid
            if outcome is Outcome.STOPPED:
                log.info("chunk %s stopped: %s", lease.chunk_id, message)
                self.leases.stop(lease, shutdown=self.stop_event.is_set())
            elif outcome is Outcome.FAIL:
                log.warning("chunk %s: job %s fails: %s", lease.chunk_id, lease.job_id, message)
                self.leases.fail(lease, message)
            else:
                if not isinstance(exc, RenderServerCrashed):
                    log.error("chunk %s: retrying after unexpected error", lease.chunk_id,
                              exc_info=exc)
                    self.server.kill()  # its state is unknown now: start clean
                delay = min(2.0 ** (lease.attempt - 1) - 1.0, 30.0)
                self.leases.retry(lease, message, delay=delay)
        except Exception:  # the lease will expire and the reaper will requeue the chunk
            log.exception("chunk %s: cannot record outcome %s", lease.chunk_id, outcome.value)

    # --- housekeeping ----------------------------------------------------------
    def _housekeeping(self) -> None:
        now = time.monotonic()
        if now >= self._next_reap:
            self._next_reap = now + self.config.reaper_s
            self.leases.reap()
        if now >= self._next_reconcile:
            self._next_reconcile = now + RECONCILE_EVERY_S
            self.leases.reconcile()

    def _pulse_loop(self) -> None:
        while not self.stop_event.wait(self.config.heartbeat_s):
            try:
                lease = self._lease
                if lease is not None and not self.leases.heartbeat(lease):
                    log.info("chunk %s: lease no longer ours", lease.chunk_id)
                self._publish("busy" if lease is not None else "idle")
            except Exception:
                log.exception("worker %s: heartbeat failed", self.id)

    def _publish(self, state: str) -> None:
        now = time.time()
        lease = self._lease
        values = dict(state=state, chunk_id=lease.chunk_id if lease else None,
                      render_pid=self._render_pid if state != "offline" else None,
                      frames_rendered=self._rendered, last_seen=now)
        try:
            with self.db.session() as s:
                n = s.execute(update(WorkerRow).where(WorkerRow.id == self.id)
                              .values(**values)).rowcount
                if n == 0:
                    s.add(WorkerRow(id=self.id, host=socket.gethostname(), pid=os.getpid(),
                                    started_at=now, **values))
        except Exception:
            log.exception("worker %s: cannot publish its state", self.id)
