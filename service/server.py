"""``hdjade serve``: the API + monitor (uvicorn), a reaper thread and local worker processes.

Local workers are separate processes (``python -m service worker --id local-N-…``), each
with its own render server, supervised here: one that dies (kill -9, out of memory) is
noticed within ``SUPERVISE_S``, its chunks are re-queued at once (``Leases.worker_lost``:
recovery in about a second, not a lease) and it is started again after a short back-off.
Stopping the server sends SIGTERM to the workers, which give their chunks back to the
queue at the next frame boundary, so a restart resumes the queued work.
"""

from __future__ import annotations

import logging
import os
import resource
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

from .config import ServiceConfig
from .db import Database
from .leases import Leases
from .queue import ChunkQueue

log = logging.getLogger(__name__)
RECONCILE_EVERY_S = 10.0
SUPERVISE_S = 0.2        # how often the supervisor looks for exited local workers
RESTART_BACKOFF_S = 1.0
STOP_GRACE_S = 30.0


def worker_command(config: ServiceConfig, worker_id: str | None = None) -> list[str]:
    """The command line of one local worker (same engines and timings as the server)."""
    named = ["--id", worker_id] if worker_id else []
    return [sys.executable, "-m", "service", "worker", *named,
            "--queue", config.resolved_queue_url, "--db", config.resolved_db_url,
            "--queue-name", config.queue_name, "--data-dir", str(config.data_path),
            "--lease", str(config.lease_s), "--heartbeat", str(config.heartbeat_s),
            "--reaper", str(config.reaper_s), "--max-attempts", str(config.max_attempts),
            "--frame-timeout", str(config.frame_timeout_s),
            "--prepare-timeout", str(config.prepare_timeout_s), "--poll", str(config.poll_s)]


class LocalWorkers:
    """Starts, restarts and stops the local worker processes. Owned by ``serve``.
    ``leases`` (optional) re-queues a dead worker's chunks the moment it is seen dead."""

    def __init__(self, config: ServiceConfig, count: int, leases: Leases | None = None):
        self.config, self.count, self.leases = config, count, leases
        self.procs: list[subprocess.Popen | None] = [None] * count
        self.ids: list[str | None] = [None] * count
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._supervise, name="hdjade-workers",
                                        daemon=True)
        self.log_dir = config.data_path / "logs"

    def start(self) -> LocalWorkers:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for i in range(self.count):
            self._spawn(i)
        self._thread.start()
        return self

    def signal_stop(self) -> None:
        """Ask every worker to stop (SIGTERM) without waiting: safe in a signal handler."""
        self._stop.set()
        for p in self.procs:
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGTERM)

    def stop(self, grace_s: float = STOP_GRACE_S) -> None:
        self.signal_stop()
        live = [p for p in self.procs if p is not None and p.poll() is None]
        deadline = time.monotonic() + grace_s
        for p in live:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("worker pid %s did not stop in %.0f s; killing", p.pid, grace_s)
                p.kill()
                p.wait(5)

    def _spawn(self, i: int) -> None:
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
        with open(self.log_dir / f"worker-{i}.log", "ab") as out:
            # A fresh id per process: a restarted worker never inherits its predecessor's leases.
            self.ids[i] = f"local-{i}-{os.uname().nodename}-{uuid.uuid4().hex[:6]}"
            self.procs[i] = subprocess.Popen(
                worker_command(self.config, self.ids[i]), stdout=out,
                stderr=subprocess.STDOUT, env=env, start_new_session=True,
                preexec_fn=_term_with_parent)  # noqa: PLW1509 - the child sets its death signal
        log.info("local worker %d started, pid %s", i, self.procs[i].pid)

    def _supervise(self) -> None:
        restart_at: dict[int, float] = {}
        while not self._stop.wait(SUPERVISE_S):
            for i, p in enumerate(self.procs):
                if self._stop.is_set():
                    return
                if p is not None and p.poll() is not None and i not in restart_at:
                    log.warning("local worker %d (pid %s) exited with %s; its chunks are "
                                "re-queued, restarting", i, p.pid, p.returncode)
                    self._release(i, p)
                    restart_at[i] = time.monotonic() + RESTART_BACKOFF_S
            for i, when in list(restart_at.items()):
                if time.monotonic() >= when and not self._stop.is_set():
                    del restart_at[i]
                    self._spawn(i)

    def _release(self, i: int, proc: subprocess.Popen) -> None:
        if self.leases is None or self.ids[i] is None:
            return
        try:
            how = f"signal {signal.Signals(-proc.returncode).name}" if proc.returncode < 0 \
                else f"status {proc.returncode}"
        except ValueError:
            how = f"status {proc.returncode}"
        try:
            n = self.leases.worker_lost(self.ids[i], f"worker {self.ids[i]} (pid {proc.pid}) "
                                                     f"exited with {how}")
            if n:
                log.warning("re-queued %d chunk(s) of dead worker %s", n, self.ids[i])
        except Exception:  # the database is down: the leases expire as before
            log.exception("cannot re-queue the chunks of dead worker %s", self.ids[i])


def _term_with_parent() -> None:
    """In the child before exec: SIGTERM it when the server dies (even by kill -9), so a
    local worker gives its chunk back instead of living on as an orphan."""
    import ctypes
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class Reaper:
    """Requeues expired leases and lost hints while the server runs (workers do it too)."""

    def __init__(self, config: ServiceConfig, db: Database, queue: ChunkQueue):
        self.config = config
        self.leases = Leases(db, queue, f"serve@{os.uname().nodename}", config.lease_s,
                             config.max_attempts)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="hdjade-reaper", daemon=True)

    def start(self) -> Reaper:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)

    def _run(self) -> None:
        next_reconcile = 0.0
        while True:
            try:
                self.leases.reap()
                if time.monotonic() >= next_reconcile:
                    next_reconcile = time.monotonic() + RECONCILE_EVERY_S
                    self.leases.reconcile()
            except Exception:
                log.exception("reaper pass failed; next in %.1f s", self.config.reaper_s)
            if self._stop.wait(self.config.reaper_s):
                return


def serve(config: ServiceConfig) -> int:
    import uvicorn

    from .api import create_app
    from .http import uvicorn_limits

    config.data_path.mkdir(parents=True, exist_ok=True)
    db = Database(config.resolved_db_url).create_all()
    queue = ChunkQueue(config.resolved_queue_url, config.queue_name)
    reaper = Reaper(config, db, queue).start()
    workers = LocalWorkers(config, config.workers, reaper.leases).start()
    app = create_app(config, db, queue)
    _raise_file_limit(config.http_max_connections)

    class Server(uvicorn.Server):
        def handle_exit(self, sig, frame):  # stop the workers while HTTP winds down
            workers.signal_stop()
            super().handle_exit(sig, frame)

    # Open event streams (the monitor's EventSource) must not hold a shutdown forever.
    server = Server(uvicorn.Config(app, host=config.host, port=config.port,
                                   log_level="warning", access_log=False,
                                   timeout_graceful_shutdown=3, **uvicorn_limits(config)))
    log.info("hdjade service on http://%s:%d (data %s, %d local workers)", config.host,
             config.port, config.data_path, config.workers)
    # uvicorn restores the handlers it found and re-raises the signal after shutdown; with
    # Python's default SIGTERM handler that would end this process before the workers are
    # stopped, so leave one that only notes it.
    signal.signal(signal.SIGTERM, lambda *_: log.info("SIGTERM: stopping"))
    try:
        server.run()
    finally:
        workers.stop()
        reaper.stop()
        queue.close()
        db.dispose()
    return 0


def _raise_file_limit(connections: int) -> None:
    """Room for the connection cap plus databases, logs and workers' pipes."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = connections * 2 + 256
    if soft != resource.RLIM_INFINITY and soft < want:
        new = want if hard == resource.RLIM_INFINITY else min(want, hard)
        resource.setrlimit(resource.RLIMIT_NOFILE, (new, hard))
        log.info("open-file limit raised from %d to %d", soft, new)
