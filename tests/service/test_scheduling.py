"""Priorities and restarts on the embedded service with one local worker."""

from __future__ import annotations

import pytest

from service import views
from service.db import Database

from .conftest import FileWatch, ServiceProcess, submit, temp_files, wait_for
from .test_embedded import SLOW_FRAME

pytestmark = [pytest.mark.service, pytest.mark.slow, pytest.mark.timeout(180)]


def test_later_high_priority_job_starts_before_queued_low_chunks(shot_dir, tmp_path):
    svc = ServiceProcess(shot_dir, workers=1, data_dir=tmp_path / "data")
    try:
        c = svc.client
        low = submit(c, shot_dir, "long.usda", "prio/low.####.exr", "1:12", chunk=1, **SLOW_FRAME)
        wait_for(lambda: c.job(low, frames=False)["frames_done"] >= 1, 60, "low job started")
        high = submit(c, shot_dir, "shot.usda", "prio/high.####.exr", "1:2", chunk=1,
                      priority=10, **SLOW_FRAME)
        submitted_at = c.job(high, frames=False)["created_at"]
        assert c.wait(high, timeout=60, poll_s=0.05)["state"] == "done"
        assert c.job(low, frames=False)["state"] == "running"  # low chunks were still queued
        high_start = min(f["started_at"] for f in c.frames(high))
        overtaken = [f for f in c.frames(low)
                     if f["started_at"] and submitted_at < f["started_at"] < high_start]
        assert len(overtaken) <= 1, overtaken  # only the chunk already in flight
        assert c.wait(low, timeout=60, poll_s=0.1)["state"] == "done"
    finally:
        svc.stop()


def test_service_restart_resumes_queued_work(shot_dir, tmp_path):
    data = tmp_path / "data"
    folder = shot_dir / "restart"
    watch = FileWatch(folder)
    svc = ServiceProcess(shot_dir, workers=1, data_dir=data)
    job_id = submit(svc.client, shot_dir, "long.usda", "restart/f.####.exr", "1:24", chunk=4,
                    **SLOW_FRAME)
    wait_for(lambda: svc.client.job(job_id, frames=False)["frames_done"] >= 3, 60,
             "three frames")
    svc.stop()  # SIGTERM: the worker finishes its frame and gives the chunk back

    db = Database(f"sqlite:///{data / 'state.db'}")
    job = views.get_job(db, job_id)
    db.dispose()
    assert job["state"] == "running" and job["frames_done"] < 24
    assert "leased" not in job["chunks"], job["chunks"]
    assert {f["state"] for f in job["frames"]} <= {"done", "queued"}

    again = ServiceProcess(shot_dir, workers=1, data_dir=data, idle=False)
    try:
        job = again.client.wait(job_id, timeout=90, poll_s=0.1)
        assert job["state"] == "done", again.log()
    finally:
        again.stop()
    seen = watch.stop()
    assert len(seen) == 24 and all(len(h) == 1 for h in seen.values()), seen
    assert temp_files(folder) == []
