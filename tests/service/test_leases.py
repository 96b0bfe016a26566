"""The chunk state machine on a real SQLite database and a real SqliteHuey queue, stepped by
hand (no workers, no renderer): hints and tickets, fencing, reaping, reconcile, outcomes."""

from __future__ import annotations

import time

import pytest

from service import views
from service.config import ServiceConfig
from service.db import Database
from service.errors import ChunkStopped, LeaseLost
from service.jobs import Jobs
from service.leases import Leases
from service.queue import ChunkQueue
from service.scheduling import HINT_WINDOW, REHINT_S


@pytest.fixture
def farm(tmp_path):
    (tmp_path / "shot.usda").write_text("#usda 1.0\n")
    config = ServiceConfig(data_dir=str(tmp_path / "data"), input_roots=(str(tmp_path),),
                           output_roots=(str(tmp_path),), lease_s=30, heartbeat_s=1,
                           max_attempts=2).validate()
    db = Database(config.resolved_db_url).create_all()
    queue = ChunkQueue(config.resolved_queue_url, config.queue_name)
    taken = []
    queue.bind(taken.append)

    class Farm:
        jobs = Jobs(config, db, queue)

        def __init__(self):
            self.db, self.queue, self.taken = db, queue, taken
            self.made = 0

        def submit(self, frames="1:4", chunk=2, priority=0, output=None):
            self.made += 1  # each job its own files: two live jobs cannot claim the same
            output = output or f"o/j{self.made}.####.exr"
            request = self.jobs.validate({"usd_path": str(tmp_path / "shot.usda"),
                                          "output_pattern": str(tmp_path / output),
                                          "frames": frames}, chunk=chunk, priority=priority)
            return self.jobs.submit(request)

        def leases(self, worker="w1"):
            return Leases(db, queue, worker, config.lease_s, config.max_attempts)

        def next_message(self):
            self.taken.clear()
            assert queue.run_next(timeout=0)
            return self.taken[0]

    yield Farm()
    queue.close()
    db.dispose()


def test_higher_priority_is_dequeued_first_and_stale_tickets_are_dropped(farm):
    low = farm.submit(frames="1:4", chunk=2, priority=0)
    high = farm.submit(frames="1:2", chunk=2, priority=50)
    first = farm.next_message()
    plan = farm.leases().claim(first)
    assert plan.lease.job_id == high
    assert farm.leases("w2").claim(first) is None  # the same message twice: dropped
    farm.jobs.set_priority(low, 100)               # re-enqueued with a new ticket
    hints = [farm.next_message() for _ in range(farm.queue.size())]
    claimed = [p for p in (farm.leases("w3").claim(m) for m in hints) if p is not None]
    assert [p.lease.job_id for p in claimed] == [low, low]  # old hints were stale
    assert views.get_job(farm.db, low)["state"] == "running"


def test_writes_are_fenced_by_the_lease_token(farm):
    job_id = farm.submit(frames="1:2", chunk=2)
    slow = farm.leases("slow")
    plan = slow.claim(farm.next_message())
    frame = plan.frames[0]
    slow.frame_started(plan.lease, frame)
    # The lease expires; the reaper requeues the chunk and another worker claims it.
    assert farm.leases("reaper").reap(now=time.time() + 60) == 1
    fresh = farm.leases("fresh").claim(farm.next_message())
    assert fresh.lease.chunk_id == plan.lease.chunk_id and fresh.lease.attempt == 2
    published = []
    with pytest.raises(LeaseLost):
        slow.frame_done(plan.lease, frame, {"wall_ms": 1.0},
                        publish=lambda: published.append("renamed"))
    assert published == []  # a stale holder never renames its file into place
    with pytest.raises(LeaseLost):
        slow.check(plan.lease)
    assert not slow.heartbeat(plan.lease)
    slow.fail(plan.lease, "stale holder's error")  # changes nothing
    job = views.get_job(farm.db, job_id)
    assert job["state"] == "running" and job["error"] is None
    assert job["frames"][0]["state"] == "queued"   # rendering → queued when requeued
    assert job["frames"][0]["attempts"] == 1


def test_cancel_revokes_the_lease_so_the_frame_in_flight_is_never_published(farm):
    job_id = farm.submit()
    leases = farm.leases()
    plan = leases.claim(farm.next_message())
    leases.frame_started(plan.lease, plan.frames[0])
    assert leases.interrupted(plan.lease) is None
    farm.jobs.cancel(job_id)
    assert isinstance(leases.interrupted(plan.lease), LeaseLost)  # the holder aborts
    published = []
    with pytest.raises(LeaseLost):
        leases.frame_done(plan.lease, plan.frames[0], {"wall_ms": 5.0},
                          publish=lambda: published.append("renamed"))
    assert published == []                      # the rename never ran
    leases.stop(plan.lease, shutdown=False)
    assert farm.leases("w2").claim(farm.next_message()) is None  # other chunk: canceled
    states = [f["state"] for f in views.get_job(farm.db, job_id)["frames"]]
    assert states == ["canceled"] * 4
    # The outputs are free at once: a new job may claim the same (still absent) files.
    assert farm.submit(output="o/j1.####.exr")


def test_pause_lets_the_frame_in_flight_finish(farm):
    job_id = farm.submit(frames="1:2", chunk=2)
    leases = farm.leases()
    plan = leases.claim(farm.next_message())
    leases.frame_started(plan.lease, plan.frames[0])
    farm.jobs.pause(job_id)
    assert leases.interrupted(plan.lease) is None
    published = []
    leases.frame_done(plan.lease, plan.frames[0], {"wall_ms": 5.0},
                      publish=lambda: published.append("renamed"))
    assert published == ["renamed"]
    with pytest.raises(ChunkStopped):
        leases.frame_started(plan.lease, plan.frames[1])


def test_retries_are_bounded_then_the_job_fails_with_the_reason(farm):
    job_id = farm.submit(frames="1:2", chunk=2)
    leases = farm.leases()
    plan = leases.claim(farm.next_message())
    assert leases.retry(plan.lease, "render server killed by signal SIGSEGV")
    plan = leases.claim(farm.next_message())
    assert not leases.retry(plan.lease, "render server killed by signal SIGSEGV")
    job = views.get_job(farm.db, job_id)
    assert job["state"] == "failed" and "SIGSEGV" in job["error"] and "2 attempts" in job["error"]
    assert farm.jobs.retry(job_id) == "running"
    plan = leases.claim(farm.next_message())
    for frame in plan.frames:
        leases.frame_started(plan.lease, frame)
        leases.frame_done(plan.lease, frame, {"wall_ms": 1.0})
    leases.complete(plan.lease)
    assert views.get_job(farm.db, job_id)["state"] == "done"


def test_pause_resume_and_shutdown_give_chunks_back_without_using_attempts(farm):
    job_id = farm.submit(frames="1:2", chunk=2)
    leases = farm.leases()
    plan = leases.claim(farm.next_message())
    farm.jobs.pause(job_id)
    with pytest.raises(ChunkStopped):
        leases.check(plan.lease)
    leases.stop(plan.lease, shutdown=False)
    assert farm.queue.size() == 0 or farm.leases().claim(farm.next_message()) is None
    assert farm.jobs.resume(job_id) == "running"
    plan = leases.claim(farm.next_message())
    assert plan.lease.attempt == 1                              # a pause is not an attempt
    leases.stop(plan.lease, shutdown=True)                      # worker shutting down
    again = leases.claim(farm.next_message())
    assert again.lease.chunk_id == plan.lease.chunk_id
    assert again.lease.attempt == 1                             # nor is a shutdown


def test_reconcile_restores_a_lost_message(farm):
    job_id = farm.submit(frames="1:2", chunk=2)
    farm.queue.flush()                                 # e.g. a consumer killed after dequeue
    assert farm.queue.size() == 0
    assert farm.leases().reconcile() == 0              # not overdue yet: no claim expected
    later = time.time() + REHINT_S + 1
    assert farm.leases().reconcile(now=later) == 1
    assert farm.leases().reconcile(now=later) == 0     # overdue again only after 2 × REHINT_S
    plan = farm.leases().claim(farm.next_message())
    assert plan is not None and plan.lease.job_id == job_id
    assert farm.leases().reconcile(now=later + 1e4) == 0  # nothing waits: all of it is leased


def test_a_job_holds_a_few_hints_whatever_its_size_and_equal_jobs_take_turns(farm):
    big = farm.submit(frames="1:5000", chunk=1)
    assert farm.queue.size() == HINT_WINDOW            # not 5,000 messages
    assert views.get_job(farm.db, big, with_frames=False)["chunks"] == {"queued": 5000}
    small = farm.submit(frames="1:2", chunk=1)
    order = []
    for _ in range(HINT_WINDOW + 2):                    # each claim puts one hint back
        plan = farm.leases().claim(farm.next_message())
        order.append(plan.lease.job_id)
    assert order[:HINT_WINDOW] == [big] * HINT_WINDOW   # the big job's hints came first
    assert order[HINT_WINDOW:] == [small, small]        # then the small one, not 4,996 more
    frames = views.get_job(farm.db, big, offset=4998, limit=5)["frames"]
    assert [(f["index"], f["time_code"], f["state"]) for f in frames] == [
        (4998, 4999.0, "queued"), (4999, 5000.0, "queued")]
