"""Fixtures for the service tests: real processes, real engines, tiny frames.

Tests that need Redis, PostgreSQL or Chromium skip with a reason when those are absent,
and fail instead when ``CI=true`` (``.ci/run`` starts them).
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest

from service.client import Client

REPO = Path(__file__).resolve().parents[2]
# 32×32, one sample per pixel, small shadow map and cube faces: llvmpipe on 2 cores.
FAST_OPTIONS = {"width": 32, "height": 32,
                "settings": {"pixelSamples": "1", "shadowMapSize": "128", "cubeFaceSize": "8"}}
LEASE_S, HEARTBEAT_S, REAPER_S = 3.0, 0.5, 0.5
PG_HOST = "127.0.0.1"


def need(ok: bool, reason: str) -> None:
    """Skip locally, fail on CI (CI=true), when a real component is missing."""
    from tests.conftest import require
    require(ok, reason)


def wait_for(predicate, timeout: float, what: str, interval: float = 0.05):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def service_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    env.pop("HDJADE_TOKEN", None)
    return env


def engine_args(data_dir: Path, queue: str | None = None, db: str | None = None,
                queue_name: str | None = None) -> list[str]:
    args = ["--data-dir", str(data_dir), "--lease", str(LEASE_S), "--heartbeat",
            str(HEARTBEAT_S), "--reaper", str(REAPER_S), "--poll", "0.05"]
    if queue:
        args += ["--queue", queue]
    if db:
        args += ["--db", db]
    if queue_name:
        args += ["--queue-name", queue_name]
    return args


class ServiceProcess:
    """``python -m service serve`` in a subprocess; ``stop()`` sends SIGTERM and waits."""

    def __init__(self, root: Path, workers: int, extra: list[str] = (), data_dir=None,
                 port: int | None = None, idle: bool = True, token: str | None = None):
        self.root, self.port = root, port or free_port()
        self.data_dir = data_dir or root / "service-data"
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = root / f"serve-{self.port}-{uuid.uuid4().hex[:4]}.log"
        cmd = [sys.executable, "-m", "service", "serve", "--port", str(self.port),
               "--workers", str(workers), "--root", str(root), *engine_args(self.data_dir),
               *extra, *(["--token", token] if token else [])]
        with open(self.log_path, "wb") as log:  # the child keeps its own descriptor
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                         env=service_env(), cwd=root)
        self.client = Client(self.url, token=token, timeout_s=10)
        try:
            self.wait_healthy(workers, idle=idle)
        except BaseException:
            self.stop()  # never leak a server (and its workers) when the start fails
            raise

    def wait_healthy(self, workers: int, timeout: float = 60.0, idle: bool = True) -> None:
        """Until /healthz answers and ``workers`` workers run a render server (and are idle,
        unless ``idle`` is False: after a restart they may be busy with resumed work)."""
        states = ("idle",) if idle else ("idle", "busy")

        def ready():
            if self.proc.poll() is not None:
                raise AssertionError(f"serve exited {self.proc.returncode}:\n{self.log()}")
            if not self.client.healthy():
                return False
            now = time.time()
            live = [w for w in self.client.workers() if w["state"] in states
                    and w["render_pid"] and now - w["last_seen"] < 5.0]
            return len(live) >= workers
        wait_for(ready, timeout, f"service with {workers} {'/'.join(states)} workers", 0.2)

    def log(self) -> str:
        text = self.log_path.read_text(errors="replace")
        for f in sorted((self.data_dir / "logs").glob("*.log")):
            text += f"\n--- {f.name}\n" + f.read_text(errors="replace")[-4000:]
        return text[-12000:]

    def stop(self, timeout: float = 40.0) -> None:
        stop_process(self.proc, timeout)


def stop_process(proc: subprocess.Popen, timeout: float) -> None:
    """SIGTERM (the service's graceful shutdown), then SIGKILL after ``timeout``."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


class WorkerProcess:
    def __init__(self, root: Path, args: list[str]):
        self.log_path = root / f"worker-{uuid.uuid4().hex[:6]}.log"
        with open(self.log_path, "wb") as log:  # the child keeps its own descriptor
            self.proc = subprocess.Popen([sys.executable, "-m", "service", "worker", *args],
                                         stdout=log, stderr=subprocess.STDOUT,
                                         env=service_env(), cwd=root)

    def stop(self, timeout: float = 30.0) -> None:
        stop_process(self.proc, timeout)


class FileWatch:
    """Polls a folder and records every (inode, mtime) each output file has had: a frame
    written twice shows two identities (os.replace gives a new inode each time)."""

    def __init__(self, folder: Path, interval: float = 0.005):
        self.folder, self.interval = folder, interval
        self.seen: dict[str, list[tuple[int, int]]] = {}
        self.temps: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            self.scan()
            time.sleep(self.interval)

    def scan(self):
        if not self.folder.is_dir():
            return
        for entry in os.scandir(self.folder):
            if entry.name.endswith(".tmp.exr"):
                self.temps.add(entry.name)
                continue
            try:
                st = entry.stat()
            except FileNotFoundError:
                continue
            ident = (st.st_ino, st.st_mtime_ns)
            history = self.seen.setdefault(entry.name, [])
            if not history or history[-1] != ident:
                history.append(ident)

    def stop(self) -> dict[str, list[tuple[int, int]]]:
        self._stop.set()
        self._thread.join()
        self.scan()
        return self.seen


def rendering_worker(svc, job_id):
    """(worker row, frame) of a frame of ``job_id`` being rendered right now, or None."""
    busy = {f["worker"]: f for f in svc.client.frames(job_id) if f["state"] == "rendering"}
    for w in svc.client.workers():
        if w["id"] in busy and w["render_pid"]:
            return w, busy[w["id"]]
    return None


@pytest.fixture
def api(tmp_path):
    """``api(**config)``: the HTTP API in-process (FastAPI TestClient on the loopback name),
    real SQLite state (or ``db_url``) and queue, no workers; ``tmp_path`` is the input
    root, ``tmp_path/renders`` the output root. The client carries ``db``, ``queue`` and
    ``config``."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # starlette's httpx deprecation notice
        from fastapi.testclient import TestClient

    from service.api import create_app
    from service.config import ServiceConfig
    from service.db import Database
    from service.queue import ChunkQueue
    made = []

    def make(db_url=None, **config):
        (tmp_path / "shot.usda").write_text("#usda 1.0\n")
        (tmp_path / "renders").mkdir(exist_ok=True)
        config.setdefault("data_dir", str(tmp_path / "data"))
        cfg = ServiceConfig(db_url=db_url, input_roots=(str(tmp_path),),
                            output_roots=(str(tmp_path / "renders"),), **config).validate()
        db = Database(cfg.resolved_db_url).create_all()
        queue = ChunkQueue(cfg.resolved_queue_url, cfg.queue_name)
        made.append((db, queue))
        # The loopback name: any other Host header is refused (DNS rebinding).
        client = TestClient(create_app(cfg, db, queue), base_url="http://127.0.0.1")
        client.db, client.queue, client.config = db, queue, cfg
        return client
    yield make
    for db, queue in made:
        queue.close()
        db.dispose()


def refused_bind(data_dir: Path, host: str) -> str:
    """``hdjade serve --host HOST`` without a token: its exit status must be 1; returns the
    last line it printed."""
    run = subprocess.run([sys.executable, "-m", "service", "serve", "--host", host,
                          "--data-dir", str(data_dir)], capture_output=True, text=True,
                         env=service_env(), timeout=60, check=False)
    assert run.returncode == 1, run.stderr
    return run.stderr.strip().splitlines()[-1]


def job_body(tmp_path: Path, **changes) -> dict:
    """A valid submission for the ``api`` fixture's roots, with ``changes``."""
    body = {"usd_path": str(tmp_path / "shot.usda"),
            "output_pattern": str(tmp_path / "renders/f.####.exr"), "frames": "1:4",
            "width": 32, "height": 32, "chunk": 2}
    body.update(changes)
    return body


def temp_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob(".*.tmp.exr")) if folder.is_dir() else []


@pytest.fixture(scope="session")
def shot_dir(tmp_path_factory) -> Path:
    """One folder with the 8-frame shot; also the service's input/output root."""
    from service.shot import write_shot

    root = tmp_path_factory.mktemp("svc")
    write_shot(root / "shot.usda", frames=8)
    write_shot(root / "long.usda", frames=48)
    (root / "broken.usda").write_text("#usda 1.0\n(\n  this is not usd\n")
    return root


@pytest.fixture(scope="session")
def embedded(shot_dir):
    """The embedded service (SQLite queue + state), 2 local workers, short leases."""
    svc = ServiceProcess(shot_dir, workers=2)
    yield svc
    svc.stop()


def submit(client: Client, root: Path, usd: str, out: str, frames: str, chunk: int = 2,
           priority: int = 0, **options) -> str:
    body = dict(FAST_OPTIONS)
    body.update(options)
    return client.submit(str(root / usd), str(root / out), frames, chunk=chunk,
                         priority=priority, **body)


def record_reference(root: Path, usd: str, out_dir: Path, frames: str) -> Path:
    """What `hdjade record` writes with the same options (the service must match it)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    sets = [a for k, v in FAST_OPTIONS["settings"].items() for a in ("--set", f"{k}={v}")]
    cmd = [sys.executable, "-m", "delegate", "record", str(root / usd),
           str(out_dir / "shot.####.exr"), "--frames", frames, "-w", "32", "--imageHeight",
           "32", *sets]
    subprocess.run(cmd, check=True, env=service_env(), capture_output=True, timeout=120)
    return out_dir


def redis_available() -> bool:
    try:
        import redis
        return bool(redis.Redis(host="127.0.0.1", port=6379, socket_timeout=1).ping())
    except Exception:  # noqa: BLE001 - a probe: any failure means no Redis here
        return False


def pg_admin_url() -> str | None:
    try:
        import psycopg
    except ImportError:
        return None
    for user in ("postgres", "root"):
        try:
            with psycopg.connect(host=PG_HOST, user=user, dbname="test", connect_timeout=2):
                return f"host={PG_HOST} user={user} dbname=test"
        except Exception:  # noqa: BLE001, S112 - a probe: try the next user
            continue
    return None


@pytest.fixture
def redis_queue():
    """A unique Huey name (Redis key prefix) on the local Redis; keys removed afterwards."""
    need(redis_available(), "Redis is not running on 127.0.0.1:6379")
    import redis
    name = f"hdjade_test_{uuid.uuid4().hex[:10]}"
    yield "redis://127.0.0.1:6379/0", name
    r = redis.Redis(host="127.0.0.1", port=6379)
    for key in r.scan_iter(f"huey.*{name}*"):
        r.delete(key)


@pytest.fixture
def pg_database():
    """A fresh PostgreSQL database for one test, dropped afterwards."""
    admin = pg_admin_url()
    need(admin is not None, f"PostgreSQL is not reachable on {PG_HOST}:5432 (database test)")
    import psycopg
    name = f"hdjade_test_{uuid.uuid4().hex[:10]}"
    user = admin.split("user=")[1].split()[0]
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    yield f"postgresql+psycopg://{user}@{PG_HOST}:5432/{name}"
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None
