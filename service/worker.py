"""A worker process: takes chunk hints from the queue, leases chunks and renders their frames
through its warm render server.

Who runs it: ``hdjade worker`` (other machines) or ``hdjade serve`` (local workers, as
``python -m service worker``). The main thread runs the loop and owns the render server; a
pulse thread renews the current lease and the worker row every ``heartbeat_s``. Every error
of a chunk maps to one outcome (``errors.outcome_of``) and the loop itself never dies: an
unexpected error is logged and the loop backs off and continues.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
import time
import uuid

from sqlalchemy import update

from .config import ServiceConfig
from .db import Database
from .db import Worker as WorkerRow
from .errors import (
    ChunkStopped,
    Outcome,
    OutputConflict,
    RenderServerCrashed,
    as_storage_error,
    outcome_of,
)
from .leases import ChunkPlan, FramePlan, Lease, Leases
from .outputs import OutputFolder, open_existing
from .queue import ChunkQueue, JobHint
from .render_server import DEFAULT_FACTORY, RenderServer

log = logging.getLogger(__name__)
RECONCILE_EVERY_S = 10.0
TILE_PROGRESS_S = 1.0  # least time between two tile-progress writes of a frame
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

    def handle(self, hint: JobHint) -> None:
        """Queue task body: never raises."""
        try:
            plan = self.leases.claim(hint)
        except Exception:
            log.exception("worker %s: cannot claim a chunk of job %s", self.id, hint.job_id)
            return
        if plan is None:
            log.debug("hint for job %s (ticket %s): nothing to claim", hint.job_id, hint.ticket)
            return
        self._lease = plan.lease
        self._publish("busy")
        try:
            self._render_chunk(plan)
            self.leases.complete(plan.lease)
        except Exception as exc:  # noqa: BLE001 - every error maps to one outcome
            self._settle(plan, exc)
        finally:
            self._lease = None
            self._publish("idle")

    # --- one chunk -------------------------------------------------------------
    def _render_chunk(self, plan: ChunkPlan) -> None:
        with _storage(f"output folder {_folder(plan)}"):
            out = OutputFolder.open(_folder(plan), _output_roots(plan))
        with out:
            out.remove_temps([os.path.basename(f.path) for f in plan.frames])
            size = self.server.prepare(plan.options, plan.lease.job_id, plan.policy,
                                       self.config.prepare_timeout_s,
                                       interrupted=lambda: self.leases.interrupted(plan.lease))
            if self.server.pid != self._render_pid:  # a new render server: show its pid
                self._render_pid = self.server.pid
                self._publish("busy")
            self._render_frames(plan, out, size)

    def _render_frames(self, plan: ChunkPlan, out: OutputFolder, size) -> None:
        lease = plan.lease
        finished = None  # (frame, stats): rendered, published with the next frame's start
        try:
            for frame in plan.frames:
                if self.stop_event.is_set():
                    raise ChunkStopped(f"worker {self.id} shutting down")
                if self._already_done(out, frame, lease.job_id, size, plan.options["aovs"]):
                    if frame.state != "done":
                        self.leases.frame_done(lease, frame, None, skipped=True)
                    continue
                done, finished = finished, None  # advance() commits it even if it raises
                self._advance(lease, out, done, start=frame)
                finished = (frame, self.server.render(
                    frame.time_code, self.config.frame_timeout_s, self._target(plan, frame),
                    interrupted=lambda: self.leases.interrupted(lease),
                    on_progress=self._tile_notes(lease, frame)))
                self._rendered += 1
        except Exception:
            if finished is not None:  # keep the frame that was written before the error
                self._record_quietly(lease, out, finished)
            raise
        if finished is not None:
            self._advance(lease, out, finished)

    def _tile_notes(self, lease: Lease, frame: FramePlan):
        """Tile progress of a frame in flight → its row, at most once a second."""
        due = [0.0]

        def note(done: int, total: int) -> None:
            now = time.monotonic()
            if now >= due[0] or done == total:
                due[0] = now + TILE_PROGRESS_S
                try:
                    self.leases.frame_progress(lease, frame, done, total)
                except Exception as e:  # noqa: BLE001 - progress is a note; the frame goes on
                    log.info("tile progress of frame %s not recorded: %s", frame.index, e)
        return note

    def _target(self, plan: ChunkPlan, frame: FramePlan) -> dict:
        """Where the render server writes the frame: a temp name of this attempt."""
        folder, name = os.path.split(frame.path)
        return {"folder": folder, "roots": _output_roots(plan), "job": plan.lease.job_id,
                "temp": OutputFolder.temp_name(name, plan.lease.token)}

    def _advance(self, lease: Lease, out: OutputFolder, done, start: FramePlan | None = None):
        """Publish ``done`` (its temp file renamed into place only if the lease is still
        ours: ``Leases.advance``) and start ``start``; a refused temp file is removed."""
        if done is None:
            self.leases.advance(lease, start=start)
            return
        frame, stats = done
        temp, name = stats["temp"], os.path.basename(frame.path)
        try:
            with _storage(f"output {frame.path}"):
                self.leases.advance(lease, frame, stats, start=start,
                                    publish=lambda: out.replace(temp, name))
        finally:
            out.unlink(temp)  # gone when published; never left behind when refused

    def _record_quietly(self, lease: Lease, out: OutputFolder, finished) -> None:
        try:
            self._advance(lease, out, finished)
        except Exception as e:  # noqa: BLE001 - fenced out or database down: a resume finds it
            log.info("frame %s not recorded: %s", finished[0].index, e)

    @staticmethod
    def _already_done(out: OutputFolder, frame: FramePlan, job_id: str, size, aovs) -> bool:
        """Resume rule: a file at the frame's name is kept only if it is a frame of this
        job (its header says so) and complete; any other file there is not ours to
        replace, so the frame fails with the reason."""
        owner = out.owner(os.path.basename(frame.path))
        if owner.kind == "absent":
            return False
        if owner.kind != "frame" or owner.job_id != job_id:
            raise OutputConflict(owner.describe(frame.path) + "; not replacing it")
        return out.is_complete(os.path.basename(frame.path), size, aovs)

    def _settle(self, plan: ChunkPlan, exc: Exception) -> None:
        lease, outcome = plan.lease, outcome_of(exc)
        message = str(exc) or type(exc).__name__
        try:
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
        if self.server.pid is None:  # crashed, timed out, killed to abandon a frame
            self._remove_temps(plan)
            try:
                self.server.start()  # a fresh one imports while the next chunk waits
            except OSError:
                log.exception("worker %s: cannot restart its render server", self.id)
            self._render_pid = self.server.pid

    @staticmethod
    def _remove_temps(plan: ChunkPlan) -> None:
        try:
            out = open_existing(_folder(plan), _output_roots(plan))
            if out is not None:
                with out:
                    out.remove_temps([os.path.basename(f.path) for f in plan.frames])
        except Exception as e:  # noqa: BLE001 - best effort: the next attempt removes them too
            log.info("temp files of chunk %s not removed: %s", plan.lease.chunk_id, e)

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
        values = {"state": state, "chunk_id": lease.chunk_id if lease else None,
                  "render_pid": self._render_pid if state != "offline" else None,
                  "frames_rendered": self._rendered, "last_seen": now}
        try:
            with self.db.session() as s:
                n = s.execute(update(WorkerRow).where(WorkerRow.id == self.id)
                              .values(**values)).rowcount
                if n == 0:
                    s.add(WorkerRow(id=self.id, host=socket.gethostname(), pid=os.getpid(),
                                    started_at=now, **values))
        except Exception:
            log.exception("worker %s: cannot publish its state", self.id)


def _folder(plan: ChunkPlan) -> str:
    return os.path.dirname(plan.frames[0].path)


def _output_roots(plan: ChunkPlan) -> list[str]:
    """The job's output roots (a job stored before roots were: its own folder)."""
    return list(plan.policy.get("output_roots") or [_folder(plan)])


@contextlib.contextmanager
def _storage(what: str):
    """OSErrors of the storage (disk full, permission…) → StorageError naming ``what``."""
    try:
        yield
    except OSError as e:
        storage = as_storage_error(e, what)
        if storage is None:
            raise
        raise storage from e
