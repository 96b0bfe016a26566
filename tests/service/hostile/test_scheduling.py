"""A job's size costs the service nothing in proportion: a 100,000-frame job with one frame a
chunk is one row and a few queue hints, its frames are paged, a small job at a higher
priority runs next whatever is queued, the background passes never read the whole queue
and /healthz says when queued work makes no progress — on both backends (embedded SQLite,
Redis + PostgreSQL)."""

from __future__ import annotations

import time

import pytest
from sqlalchemy import func, select, update

from service.db import Chunk, Frame, Job
from service.leases import Leases
from service.queue import JobHint
from service.scheduling import HINT_WINDOW

from ..conftest import job_body, submit, wait_for
from .conftest import MiB, post_json

pytestmark = [pytest.mark.service, pytest.mark.timeout(300)]
BIG = 100_000


@pytest.fixture(params=["sqlite", "postgresql"])
def state_db(request):
    """The state database of each backend: None (embedded SQLite) or a fresh PostgreSQL."""
    if request.param == "sqlite":
        return None
    return request.getfixturevalue("pg_database")


def _rows(db, table, job_id) -> int:
    with db.read() as s:
        return s.scalar(select(func.count()).select_from(table).where(table.job_id == job_id))


def test_a_100000_frame_chunk_1_job_is_one_row_and_a_few_hints(api, tmp_path, state_db):
    client = api(db_url=state_db)
    assert post_json(client, job_body(tmp_path, frames="1:2")).status_code == 201  # warm
    body = job_body(tmp_path, frames=f"1:{BIG}", chunk=1,
                    output_pattern=str(tmp_path / "renders/big/f.######.exr"))
    t0 = time.perf_counter()
    r = post_json(client, body)
    took = time.perf_counter() - t0
    assert r.status_code == 201, r.text
    job_id = r.json()["id"]
    print(f"100,000-frame chunk-1 submit: {took * 1e3:.0f} ms (before: 134.9 s)")
    assert took < 5.0
    assert client.queue.size() == 1 + HINT_WINDOW       # the warm-up job's and its own
    assert _rows(client.db, Chunk, job_id) == 0 and _rows(client.db, Frame, job_id) == 0
    # Its frames are paged: the default page, and any page by offset.
    page = client.get(f"/api/jobs/{job_id}")
    job = page.json()
    print(f"GET /api/jobs/{{id}}: {len(page.content) / 1e3:.0f} kB (before: 19,479 kB)")
    assert len(page.content) < MiB and len(job["frames"]) == 1000
    assert job["frames_total"] == BIG and job["chunks"] == {"queued": BIG}
    tail = client.get(f"/api/jobs/{job_id}/frames?offset={BIG - 3}&limit=50").json()
    assert [(f["index"], f["time_code"], f["path"].rsplit("/", 1)[1]) for f in tail] == [
        (i, float(i + 1), f"f.{i + 1:06d}.exr") for i in range(BIG - 3, BIG)]
    assert client.get(f"/api/jobs/{job_id}?limit=10001").status_code == 422
    # A second job onto the same files is refused with the frame named, in bounded time.
    r = post_json(client, dict(body, frames=f"{BIG}:{BIG + 5}"))
    assert r.status_code == 409 and "f.100000.exr is claimed by live job" in r.json()["detail"]


def test_background_passes_never_read_the_queue(api, tmp_path, state_db, monkeypatch):
    client = api(db_url=state_db)
    job_id = post_json(client, job_body(tmp_path, frames=f"1:{BIG}", chunk=1)).json()["id"]
    client.queue.flush()                                   # its hints lost
    monkeypatch.setattr(client.queue, "pending", lambda: pytest.fail("reads the queue"))
    leases = Leases(client.db, client.queue, "reaper", 30, 3)
    later = time.time() + 60
    assert leases.reconcile(now=later) == 1 and client.queue.size() == 1
    for _ in range(3):                                     # three leases, then all expire
        assert leases.claim(JobHint(job_id, 1)) is not None
    assert leases.reap(now=later + 60, batch=2) == 2       # a bounded batch per pass
    assert leases.reap(now=later + 60, batch=2) == 1
    with client.db.read() as s:
        states = s.execute(select(Chunk.state, func.count()).where(Chunk.job_id == job_id)
                           .group_by(Chunk.state)).all()
    assert dict(states) == {"queued": 3}                   # rows only for claimed chunks


def test_healthz_says_stalled_when_queued_work_makes_no_progress(api, tmp_path, state_db):
    client = api(db_url=state_db, stall_s=30)
    job_id = post_json(client, job_body(tmp_path)).json()["id"]
    health = client.get("/healthz")
    assert health.status_code == 200 and health.json()["waiting_jobs"] == 1
    with client.db.session() as s:                          # submitted a minute ago, and
        s.execute(update(Job).values(created_at=time.time() - 60))  # no worker since
    stalled = client.get("/healthz")
    assert stalled.status_code == 503, stalled.text
    health = stalled.json()
    assert health["status"] == "stalled" and health["idle_s"] >= 59
    assert "1 job(s) wait for a worker and nothing progressed" in health["detail"]
    assert Leases(client.db, client.queue, "w", 30, 3).claim(JobHint(job_id, 1)) is not None
    assert client.get("/healthz").json()["status"] == "ok"  # a claim is progress


def test_a_small_high_priority_job_runs_next_behind_a_100000_frame_job(one_worker, shot_dir):
    c = one_worker.client
    t0 = time.monotonic()
    big = submit(c, shot_dir, "long.usda", f"{id(c)}-big/f.######.exr", f"1:{BIG}", chunk=1)
    submitted_in = time.monotonic() - t0
    wait_for(lambda: c.job(big, frames=False)["frames_done"] >= 2, 60, "the big job running")
    t1 = time.monotonic()
    small = submit(c, shot_dir, "shot.usda", f"{id(c)}-small/f.####.exr", "1", chunk=1,
                   priority=100)
    done = c.wait(small, timeout=60, poll_s=0.05)
    waited = time.monotonic() - t1
    print(f"100,000-frame submit {submitted_in * 1e3:.0f} ms; priority-100 job done "
          f"{waited:.2f} s after its submit")
    assert submitted_in < 5.0 and done["state"] == "done", one_worker.log()
    assert waited < 60.0
    health = c.request("GET", "/healthz")
    assert health["queue"] <= 2 * HINT_WINDOW and health["status"] == "ok"
    assert c.cancel(big) == "canceled"
    assert [f["state"] for f in c.frames(big, offset=BIG - 2)] == ["canceled"] * 2
