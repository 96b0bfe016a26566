"""A worker in-process on Huey's immediate mode (``memory://``): ``submit`` runs the chunk
task inline through the real render server and Recorder — the queue stepped without sleeps."""

from __future__ import annotations

import math

import pytest

from delegate.record import frame_is_done, parse_frames
from service import views
from service.config import ServiceConfig
from service.jobs import Jobs
from service.worker import Worker

from .conftest import FAST_OPTIONS

pytestmark = [pytest.mark.service, pytest.mark.timeout(120)]


@pytest.fixture
def worker(shot_dir, tmp_path):
    config = ServiceConfig(data_dir=str(tmp_path), queue_url="memory://",
                           input_roots=(str(shot_dir),), output_roots=(str(tmp_path),),
                           max_attempts=2).validate()
    w = Worker(config, worker_id="inline")
    yield w, Jobs(config, w.db, w.queue)
    w.server.close()
    w.db.dispose()


def _submit(jobs, shot_dir, tmp_path, usd, frames, **options):
    body = {"usd_path": str(shot_dir / usd), "output_pattern": str(tmp_path / "o/f.####.exr"),
            "frames": frames, **FAST_OPTIONS, **options}
    body["settings"] = sorted(body["settings"].items())
    return jobs.submit(jobs.validate(body, chunk=2))


def test_immediate_mode_renders_at_submit_and_reuses_the_warm_recorder(worker, shot_dir,
                                                                       tmp_path):
    w, jobs = worker
    job_id = _submit(jobs, shot_dir, tmp_path, "shot.usda", "1:4")
    job = views.get_job(w.db, job_id)           # done when submit() returned
    assert job["state"] == "done" and job["chunks"] == {"done": 2}
    assert all(frame_is_done(f["path"], 32, 32, ("color",)) for f in job["frames"])
    pid = w.server.pid
    again = _submit(jobs, shot_dir, tmp_path, "shot.usda", "5:6")
    assert views.get_job(w.db, again)["state"] == "done"
    assert w.server.pid == pid                  # same process, same warm Recorder


def test_user_errors_fail_the_job_at_once_without_retry(worker, shot_dir, tmp_path):
    w, jobs = worker
    job_id = _submit(jobs, shot_dir, tmp_path, "broken.usda", "1:4")
    job = views.get_job(w.db, job_id)
    assert job["state"] == "failed" and "broken.usda" in job["error"]
    assert [e["kind"] for e in views.events(w.db, job_id)].count("retry") == 0
    ok = _submit(jobs, shot_dir, tmp_path, "shot.usda", "1:2")
    assert views.get_job(w.db, ok)["state"] == "done"  # the worker carries on


@pytest.mark.parametrize("default_time", [False, True])
def test_without_frames_one_literal_frame_at_earliest_or_default_time(worker, shot_dir, tmp_path,
                                                                      default_time):
    w, jobs = worker
    (t,) = parse_frames(None, default_time)   # Usd.TimeCode.EarliestTime() or Default() (NaN)
    expected = None if math.isnan(t) else t
    body = {"usd_path": str(shot_dir / "shot.usda"), "output_pattern": str(tmp_path / "one.exr"),
            "default_time": default_time, **FAST_OPTIONS}
    body["settings"] = sorted(body["settings"].items())
    job = views.get_job(w.db, jobs.submit(jobs.validate(body)))
    assert job["state"] == "done", job["error"]
    assert [(f["time_code"], f["path"]) for f in job["frames"]] == [(expected,
                                                                     str(tmp_path / "one.exr"))]
    assert frame_is_done(str(tmp_path / "one.exr"), 32, 32, ("color",))
