"""Hostile requests and failures: each numbered failure of issue 13, reproduced and held.

1 unbounded frame specs · 2 one job's failed load failing another · 3 a stale or canceled
attempt replacing another job's frame · 4 reads outside the input roots · 5 writes outside
after a symlink swap · 6 overwriting any file in the output root · 7 public binds, Host
headers, frame and content policies · 8 idle connections and huge bodies · 9 a dead
worker noticed only by its lease · 10 answers of 500 · 11 disk full · 12 values the
renderer rejects accepted at submit; storage errors classified differently; cancel
waiting for the frame in flight.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

from delegate.io.exr import exr_file, write_exr
from delegate.render.frame import Frame
from service import views
from service.config import ServiceConfig
from service.db import Database, Job
from service.errors import (ConfigError, LeaseLost, Outcome, StorageError, as_storage_error,
                            outcome_of)
from service.jobs import Jobs
from service.leases import Leases
from service.outputs import OutputFolder
from service.queue import ChunkQueue
from service.worker import Worker

from .conftest import (FAST_OPTIONS, FileWatch, ServiceProcess, service_env, submit,
                       temp_files, wait_for)

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette's httpx deprecation notice
    from fastapi.testclient import TestClient

pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]
SLOW_FRAME = {"width": 96, "height": 96, "settings": {"pixelSamples": "3"}}
MiB = 2**20


# --- in-process API on real SQLite / PostgreSQL --------------------------------------
@pytest.fixture(params=["sqlite"])
def api(request, tmp_path):
    made = []

    def make(db_url=None, **config):
        (tmp_path / "shot.usda").write_text("#usda 1.0\n")
        (tmp_path / "renders").mkdir(exist_ok=True)
        cfg = ServiceConfig(data_dir=str(tmp_path / "data"), db_url=db_url,
                            input_roots=(str(tmp_path),),
                            output_roots=(str(tmp_path / "renders"),), **config).validate()
        db = Database(cfg.resolved_db_url).create_all()
        queue = ChunkQueue(cfg.resolved_queue_url, cfg.queue_name)
        from service.api import create_app
        made.append((db, queue))
        client = TestClient(create_app(cfg, db, queue), base_url="http://127.0.0.1")
        client.db, client.queue, client.config = db, queue, cfg
        return client
    yield make
    for db, queue in made:
        queue.close()
        db.dispose()


def _job(tmp_path, **changes):
    body = {"usd_path": str(tmp_path / "shot.usda"),
            "output_pattern": str(tmp_path / "renders/f.####.exr"), "frames": "1:4",
            "width": 32, "height": 32, "chunk": 2}
    body.update(changes)
    return body


def _post(client, body, **headers):
    """JSON as a client sends it: lone surrogates travel as \\udXXX escapes."""
    return client.post("/api/jobs", content=json.dumps(body),
                       headers={"content-type": "application/json", **headers})


# --- a worker in-process: immediate mode (renders at submit) or stepped by hand -------
class Farm:
    """``inside`` is an input root (with the shot), ``outside`` is not a root of anything,
    ``renders`` is the output root."""

    def __init__(self, tmp_path: Path, shot_dir: Path, stepped: bool = False):
        self.inside, self.outside, self.renders = (tmp_path / n for n in
                                                    ("in", "out", "renders"))
        for d in (self.inside, self.outside, self.renders):
            d.mkdir(exist_ok=True)
        queue = f"sqlite:///{tmp_path / 'queue.db'}" if stepped else "memory://"
        self.config = ServiceConfig(data_dir=str(tmp_path / "data"), queue_url=queue,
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


def _bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


# === 1. one request took the API down =================================================
@pytest.mark.parametrize("spec", ["inf", "-inf", "inf:inf", "1:100000000",
                                  "1:50000,1:50001", "0:1x0.0000001"])
def test_1_unbounded_frame_specs_answer_422_in_constant_memory(api, tmp_path, spec):
    client = api()
    assert _post(client, _job(tmp_path, frames="1:2")).status_code == 201  # warm imports
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        r = _post(client, _job(tmp_path, frames=spec, output_pattern=str(
            tmp_path / "renders/g.####.exr")))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    elapsed = time.perf_counter() - t0
    assert r.status_code == 422, r.text
    assert "--frames" in r.json()["detail"]
    assert ("not a finite number" in r.json()["detail"]
            or "more than 100000 frames" in r.json()["detail"])
    # Before: 23.9 GB for "inf"; 200 MB and 2.6 s per million frames for 1:100000000.
    assert peak < 4 * MiB, f"{spec!r}: {peak / MiB:.1f} MiB"
    assert elapsed < 2.0, f"{spec!r}: {elapsed:.2f} s"
    assert len(client.get("/api/jobs").json()) == 1


# === 2. one user's bad job failed another's ===========================================
def test_2_a_failed_load_leaves_the_render_server_clean_for_the_next_job(farm):
    first = farm.submit(farm.shot, "iso/a.####.exr", "1:2")
    assert farm.job(first)["state"] == "done"
    pid = farm.worker.server.pid
    bad_camera = farm.submit(farm.shot, "iso/b.####.exr", "1:2", camera="/nope")
    broken = farm.submit(farm.shot.parent / "broken.usda", "iso/c.####.exr", "1:2")
    # The same options as the first job: before, the server's stale key made this job
    # render with the failed job's Recorder ("camera '/nope': not found", 3 attempts).
    again = farm.submit(farm.shot, "iso/a.####.exr", "3:4")
    assert farm.job(bad_camera)["state"] == "failed" and "/nope" in farm.job(bad_camera)["error"]
    assert farm.job(broken)["state"] == "failed" and "broken.usda" in farm.job(broken)["error"]
    job = farm.job(again)
    assert job["state"] == "done", job["error"]
    assert [f["attempts"] for f in job["frames"]] == [1, 1]       # the first attempt
    assert farm.events(again, "retry") == [] and farm.events(bad_camera, "retry") == []
    assert farm.worker.server.pid == pid                          # no render-server restart
    claims = [e for e in farm.events(again, "claimed")]
    assert [e["message"].endswith("(attempt 1)") for e in claims] == [True]


# === 10. answers of 500 ===============================================================
@pytest.mark.parametrize("field", ["usd_path", "output_pattern", "name", "camera", "frames"])
@pytest.mark.parametrize("bad", ["\ud800", "a\x00b"])
def test_10_surrogates_and_nul_bytes_answer_422_naming_the_field(api, tmp_path, field, bad):
    client = api()
    value = {"usd_path": str(tmp_path / "shot.usda") + bad,
             "output_pattern": str(tmp_path / "renders/f.####.exr") + bad,
             "frames": "1:2" + bad}.get(field, "x" + bad)
    r = _post(client, _job(tmp_path, **{field: value}))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail.startswith(f"{field}: ")
    if bad == "\ud800":  # pydantic refuses it while parsing; clean_text if it gets through
        assert "unicode string" in detail or "lone surrogate U+D800" in detail, detail
    else:
        assert "control character U+0000" in detail, detail
    assert client.get("/api/jobs").json() == []


def test_10_ids_indexes_and_event_ids_answer_4xx(api, tmp_path):
    client = api()
    job_id = _post(client, _job(tmp_path)).json()["id"]
    for index in (10**30, 2**31, -1):
        r = client.get(f"/api/jobs/{job_id}/frames/{index}/thumbnail")
        assert r.status_code == 422, (index, r.text)
    r = client.get("/api/events", headers={"Last-Event-ID": "abc"})
    assert r.status_code == 400 and "Last-Event-ID 'abc'" in r.json()["detail"]
    assert client.get("/api/events?after=1000000000000000000000").status_code == 422
    for bad in ("%00", "%ED%A0%80", "x" * 60, "../" + job_id):
        assert client.get(f"/api/jobs/{bad}").status_code in (404, 422)
    assert client.get("/api/jobs?state=bogus").status_code == 422
    assert client.put(f"/api/jobs/{job_id}/priority", json={"priority": 10**30}).status_code == 422


def test_10_a_surrogate_stored_by_an_earlier_version_never_breaks_a_page(api, tmp_path):
    client = api()
    job_id = _post(client, _job(tmp_path)).json()["id"]
    with client.db.session() as s:  # what a camera with a surrogate used to store: the
        job = s.get(Job, job_id)      # options JSON keeps it as an escape, read back raw
        options = json.loads(job.options_json)
        job.options_json = json.dumps(dict(options, camera="cam\ud800"))
    for path in (f"/api/jobs/{job_id}", "/api/jobs", f"/api/jobs/{job_id}/log"):
        r = client.get(path)
        assert r.status_code == 200, (path, r.text)
    assert client.get(f"/api/jobs/{job_id}").json()["options"]["camera"] == "cam\\ud800"


def test_10_postgres_refuses_nothing_the_api_accepted(api, tmp_path, pg_database):
    client = api(db_url=pg_database)
    assert _post(client, _job(tmp_path, name="a\x00b")).status_code == 422
    assert _post(client, _job(tmp_path, output_pattern=str(tmp_path / "renders/\ud800.####.exr"))
                 ).status_code == 422
    job_id = _post(client, _job(tmp_path)).json()["id"]
    assert client.get(f"/api/jobs/{job_id}/frames/{2**31}/thumbnail").status_code == 422
    assert client.get(f"/api/jobs/{job_id}/frames/3/thumbnail").status_code == 404
    assert client.get(f"/api/events?job={job_id}&after={2**31}").status_code == 422
    assert client.get("/api/jobs/%00").status_code == 404


# === 12. values the renderer rejects were accepted at submit ==========================
@pytest.mark.parametrize("changes, field, needle", [
    ({"width": 0}, "width", "0 not in [16, 16384]"),
    ({"width": 20000}, "width", "20000 not in [16, 16384]"),
    ({"height": 8}, "height", "8 not in [16, 16384]"),
    ({"width": 10**30}, "width", "not in [16, 16384]"),
    ({"aovs": ["color", "nope"]}, "aovs", "unknown 'nope'"),
    ({"aovs": []}, "aovs", "at least one"),
    ({"purposes": ["bogus"]}, "purposes", "unknown 'bogus'"),
    ({"complexity": "ultra"}, "complexity", "must be low, medium, high or veryhigh"),
    ({"camera": "c" * (1 << 17)}, "camera", "at most 1024 characters"),  # 1 MB: 413
    ({"camera": "not a path!"}, "camera", "not an absolute prim path or a prim name"),
    ({"render_settings_prim": "Render/s"}, "render_settings_prim", "not an absolute prim"),
    ({"mask": ["/World", "bad path"]}, "mask[1]", "not an absolute prim path"),
    ({"output_pattern": "renders/f.####.png"}, "output_pattern", "ending in .exr"),
    ({"output_pattern": "renders/.f.####.exr"}, "output_pattern", "reserved for temp"),
    ({"settings": {"pixelSamples": "99"}}, "pixelSamples", "must be 1..8"),
    ({"settings": {"nope": "1"}}, "nope", "unknown render setting"),
    ({"settings": {"exrType": "x" * 2000}}, "settings", "at most 1024 characters"),
    ({"settings": {f"k{i}": "1" for i in range(65)}}, "settings", "at most 64 items"),
    ({"frames": "1:3", "output_pattern": "renders/f.exr"}, "f.exr", "exactly one frame"),
    ({"frames": "1e300"}, "output_pattern", "longer than the file system allows"),
    ({"chunk": 0}, "chunk", "greater than or equal to 1"),
])
def test_12_what_the_renderer_rejects_answers_422_at_submit(api, tmp_path, changes, field,
                                                            needle):
    client = api()
    r = _post(client, _job(tmp_path, **changes))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert field in detail and needle in detail, detail
    assert len(detail) < 400  # a 1 MB camera name is not echoed
    assert client.get("/api/jobs").json() == []


def test_12_disk_full_and_permission_errors_have_one_outcome():
    with open("/dev/full", "wb", buffering=0) as full:  # a real ENOSPC from the kernel
        with pytest.raises(OSError) as enospc:
            full.write(b"x")
    errors = [enospc.value, PermissionError(errno.EACCES, "Permission denied"),
              OSError(errno.EROFS, "Read-only file system"), OSError(errno.EDQUOT, "quota"),
              RuntimeError("Cannot write image file: No space left on device")]
    assert [outcome_of(e) for e in errors] == [Outcome.FAIL] * 5
    assert outcome_of(OSError(errno.EIO, "I/O error")) is Outcome.RETRY  # transient
    wrapped = as_storage_error(enospc.value, "output folder /shots/out")
    assert isinstance(wrapped, StorageError) and wrapped.code == "ENOSPC"
    assert str(wrapped) == "output folder /shots/out: No space left on device (ENOSPC)"
    assert outcome_of(wrapped) is Outcome.FAIL
