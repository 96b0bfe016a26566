"""Failures noticed and reported at once: a dead worker (9), full disks (11): failures of
issue 13, reproduced and held.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from service.leases import Leases
from service.scheduling import REHINT_S
from tests.conftest import require

from ..conftest import (
    ServiceProcess,
    job_body,
    rendering_worker,
    submit,
    temp_files,
    wait_for,
)
from .conftest import SLOW_FRAME, Farm, MiB, post_json

pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]


# === 9. a dead worker was noticed only when its lease expired =========================
def test_9_serve_requeues_a_dead_workers_chunk_in_seconds_not_a_lease(shot_dir, tmp_path):
    svc = ServiceProcess(shot_dir, workers=1, data_dir=tmp_path / "data",
                         extra=["--lease", "60"])
    try:
        c = svc.client
        job = submit(c, shot_dir, "long.usda", "dead/f.####.exr", "1:12", chunk=12, **SLOW_FRAME)
        wait_for(lambda: c.job(job, frames=False)["frames_done"] >= 1, 60, "a frame done")
        worker, _frame = wait_for(lambda: rendering_worker(svc, job), 30, "a frame in flight")
        os.kill(worker["pid"], signal.SIGKILL)
        killed = time.time()
        retry = wait_for(lambda: [e for e in c.log(job, 100) if e["kind"] == "retry"], 10,
                         "the chunk re-queued")[0]
        recovered_in = retry["ts"] - killed
        assert "exited with signal SIGKILL" in retry["message"], retry
        print(f"dead worker: chunk re-queued {recovered_in:.2f} s after the kill (lease 60 s)")
        assert recovered_in < 3.0, f"{recovered_in:.1f} s (lease: 60 s)"
        assert c.wait(job, timeout=120, poll_s=0.2)["state"] == "done", svc.log()
        assert temp_files(shot_dir / "dead") == []
        assert sorted(p.name for p in (shot_dir / "dead").glob("*.exr")) == \
            [f"f.{i:04d}.exr" for i in range(1, 13)]
    finally:
        svc.stop()


# === 11. disk full ====================================================================
def test_11_healthz_reports_free_space_and_degrades_when_low(api):
    client = api()
    health = client.get("/healthz").json()
    assert health["ok"] and health["status"] == "ok"
    assert health["data_free_bytes"] > 0 and health["output_free_bytes"] > 0
    low = api(min_free_bytes=2**62)
    r = low.get("/healthz")
    assert r.status_code == 503
    assert r.json()["status"] == "degraded" and "MiB free" in r.json()["detail"]


def test_11_submit_on_a_full_database_disk_says_no_job_was_created(api, tmp_path, monkeypatch):
    import sqlite3

    from sqlalchemy import event
    client = api()
    engine, writes = client.db.engine, []
    commit = engine.dialect.do_commit

    def note(_conn, _cursor, statement, *_args):
        writes.append(statement.startswith("INSERT INTO jobs"))

    def full(dbapi_conn):  # what SQLite raises when the disk fills while committing a job
        if any(writes):
            writes.clear()
            raise sqlite3.OperationalError("database or disk is full")
        writes.clear()
        commit(dbapi_conn)
    event.listen(engine, "before_cursor_execute", note)
    monkeypatch.setattr(engine.dialect, "do_commit", full)
    r = post_json(client, job_body(tmp_path), **{"Idempotency-Key": "k" * 16})
    assert r.status_code == 507, r.text
    assert "no job was created" in r.json()["detail"]
    monkeypatch.undo()
    event.remove(engine, "before_cursor_execute", note)
    assert client.get("/api/jobs").json() == []
    # The client retries with the same key: one job, whatever number of tries; the retry
    # gets the first answer again.
    first = post_json(client, job_body(tmp_path), **{"Idempotency-Key": "k" * 16})
    again = post_json(client, job_body(tmp_path), **{"Idempotency-Key": "k" * 16})
    assert (first.status_code, again.status_code) == (201, 201)
    assert first.json() == again.json()
    assert len(client.get("/api/jobs").json()) == 1


def test_11_a_queue_failure_after_the_commit_still_answers_the_created_job(api, tmp_path,
                                                                          monkeypatch):
    client = api()

    def down(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(client.queue, "put", down)
    r = post_json(client, job_body(tmp_path))
    assert r.status_code == 201, r.text
    monkeypatch.undo()
    assert client.queue.size() == 0
    leases = Leases(client.db, client.queue, "reaper", 30, 3)
    assert leases.reconcile(now=time.time() + REHINT_S + 1) == 1  # its hint back
    assert client.queue.size() == 1


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs (real ENOSPC), where this machine lets us mount one."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)],
                          capture_output=True, check=False)
    require(made.returncode == 0, f"cannot mount a tmpfs here ({made.stderr.decode().strip()});"
                                  " the injected disk-full tests cover the same paths")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(folder: Path, keep: int = 0) -> None:
    with open(folder / "filler", "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
        except OSError:
            pass
    if keep:
        os.truncate(folder / "filler", max(0, (folder / "filler").stat().st_size - keep))


def test_11_a_full_output_disk_fails_the_job_at_once_with_the_reason(small_disk, shot_dir,
                                                                     tmp_path):
    farm = Farm(tmp_path, shot_dir, renders=small_disk)
    try:
        _fill(small_disk, keep=2048)  # room for the folder, not for a frame
        job = farm.job(farm.submit(farm.shot, "full/f.####.exr", "1:4", chunk=4,
                                   width=128, height=128))
        assert job["state"] == "failed", job
        assert "No space left on device (ENOSPC)" in job["error"]
        assert farm.events(job["id"], "retry") == []        # not retried: the same outcome
        assert temp_files(farm.renders / "full") == []      # as EACCES, EROFS, EDQUOT
    finally:
        farm.close()


def test_11_a_full_database_disk_answers_507_and_healthz_degrades(small_disk, api, tmp_path):
    client = api(data_dir=str(small_disk / "data"), min_free_bytes=MiB)
    assert client.get("/healthz").json()["ok"]
    _fill(small_disk)
    r = post_json(client, job_body(tmp_path))
    assert r.status_code == 507 and "no job was created" in r.json()["detail"], r.text
    health = client.get("/healthz")
    assert health.status_code == 503 and health.json()["data_free_bytes"] < MiB
    (small_disk / "filler").unlink()
    assert client.get("/api/jobs").json() == []
    assert post_json(client, job_body(tmp_path)).status_code == 201
