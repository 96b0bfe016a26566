"""What the hostile-input suites share: an in-process farm (a worker that renders at submit,
or one stepped by hand), JSON posts as a client sends them, and frame sizes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from service import views
from service.config import ServiceConfig
from service.jobs import Jobs
from service.worker import Worker

from ..conftest import (
    FAST_OPTIONS,
    ServiceProcess,
    WorkerProcess,
    engine_args,
    wait_for,
)

SLOW_FRAME = {"width": 96, "height": 96, "settings": {"pixelSamples": "3"}}
# a frame several cancel polls long (~1.4 s here; the vertex glow made the old 384², 5²
# samples frame 0.35 s, within one 0.25 s poll of the cancel bound)
LONG_FRAME = {"width": 768, "height": 768, "settings": {"pixelSamples": "7"}}
MiB = 2**20


def post_json(client, body, **headers):
    """JSON as a client sends it: lone surrogates travel as \\udXXX escapes."""
    return client.post("/api/jobs", content=json.dumps(body),
                       headers={"content-type": "application/json", **headers})


# --- a worker in-process: immediate mode (renders at submit) or stepped by hand -------
class Farm:
    """``inside`` is an input root (with the shot), ``outside`` is not a root of anything,
    ``renders`` is the output root."""

    def __init__(self, tmp_path: Path, shot_dir: Path, stepped: bool = False,
                 renders: Path | None = None, db_url: str | None = None):
        self.inside, self.outside = tmp_path / "in", tmp_path / "out"
        self.renders = renders or tmp_path / "renders"
        for d in (self.inside, self.outside, self.renders):
            d.mkdir(exist_ok=True)
        queue = f"sqlite:///{tmp_path / 'queue.db'}" if stepped else "memory://"
        self.config = ServiceConfig(data_dir=str(tmp_path / "data"), queue_url=queue,
                                    db_url=db_url,
                                    input_roots=(str(self.inside), str(shot_dir)),
                                    output_roots=(str(self.renders),), max_attempts=3,
                                    lease_s=30, heartbeat_s=1).validate()
        self.worker = Worker(self.config, worker_id="hostile")
        self.jobs = Jobs(self.config, self.worker.db, self.worker.queue)
        self.shot = shot_dir / "shot.usda"

    def submit(self, usd, out: str, frames: str = "1:2", chunk: int = 2, **options) -> str:
        body = {"usd_path": str(usd), "output_pattern": str(self.renders / out),
                "frames": frames, **FAST_OPTIONS, **options}
        body["settings"] = sorted(body["settings"].items())
        return self.jobs.submit(self.jobs.validate(body, chunk=chunk))

    def step(self) -> bool:
        return self.worker.queue.run_next(timeout=2)

    def job(self, job_id: str) -> dict:
        return views.get_job(self.worker.db, job_id)

    def events(self, job_id: str, kind: str) -> list[dict]:
        return [e for e in views.events(self.worker.db, job_id) if e["kind"] == kind]

    def close(self):
        self.worker.server.close()
        self.worker.queue.close()
        self.worker.db.dispose()


@pytest.fixture
def farm(tmp_path, shot_dir):
    f = Farm(tmp_path, shot_dir)
    yield f
    f.close()


@pytest.fixture
def stepped(tmp_path, shot_dir):
    f = Farm(tmp_path, shot_dir, stepped=True)
    yield f
    f.close()


def file_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(params=["embedded", "distributed"])
def one_worker(request, shot_dir, tmp_path):
    """A service with one worker: ``serve --workers 1`` (SQLite), or an API-only ``serve``
    and one ``hdjade worker`` on Redis + PostgreSQL."""
    if request.param == "embedded":
        svc = ServiceProcess(shot_dir, workers=1, data_dir=tmp_path / "data")
        yield svc
        svc.stop()
        return
    queue_url, name = request.getfixturevalue("redis_queue")
    db = request.getfixturevalue("pg_database")
    engines = ["--queue", queue_url, "--queue-name", name, "--db", db]
    svc = ServiceProcess(shot_dir, workers=0, data_dir=tmp_path / "api", extra=engines)
    worker = WorkerProcess(tmp_path, engine_args(tmp_path / "w", queue_url, db, name))
    try:
        wait_for(lambda: [w for w in svc.client.workers() if w["render_pid"]], 60, "a worker")
        yield svc
    finally:
        worker.stop()
        svc.stop()
