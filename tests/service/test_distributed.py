"""Distributed end to end: PriorityRedisHuey on a real Redis, state on a real PostgreSQL,
an API-only server and two `hdjade worker` processes (unique key prefix and database)."""

from __future__ import annotations

import time

import pytest

from delegate.record import frame_is_done

from .conftest import (
    FileWatch,
    ServiceProcess,
    WorkerProcess,
    engine_args,
    submit,
    temp_files,
    wait_for,
)

pytestmark = [pytest.mark.service, pytest.mark.slow, pytest.mark.timeout(180)]


def test_redis_and_postgres_with_two_workers(shot_dir, tmp_path, redis_queue, pg_database):
    queue_url, queue_name = redis_queue
    engines = ["--queue", queue_url, "--queue-name", queue_name, "--db", pg_database]
    svc = ServiceProcess(shot_dir, workers=0, data_dir=tmp_path / "api", extra=engines)
    workers = []
    folder = shot_dir / "dist"
    watch = FileWatch(folder)
    try:
        c = svc.client
        # Queued before any worker exists: the priority queue must hand out `high` first.
        low = submit(c, shot_dir, "long.usda", "dist/low.####.exr", "1:8", chunk=2)
        high = submit(c, shot_dir, "shot.usda", "dist/high.####.exr", "1:2", chunk=2,
                      priority=5)
        args = engine_args(tmp_path / "w", queue_url, pg_database, queue_name)
        workers = [WorkerProcess(tmp_path, args + ["--id", f"dist-{i}"]) for i in range(2)]
        for job_id in (high, low):
            assert c.wait(job_id, timeout=90, poll_s=0.1)["state"] == "done", svc.log()
        seen = watch.stop()

        # Two workers dequeue at once: the hint order is exact (see the queue test below),
        # the order their claims commit is not; `high` is among the first two.
        claims = sorted((e for e in c.log(high, 100) + c.log(low, 100)
                         if e["kind"] == "claimed"), key=lambda e: e["id"])
        assert high in [e["job_id"] for e in claims[:2]], claims
        frames = c.frames(low) + c.frames(high)
        assert {f["worker"] for f in frames} == {"dist-0", "dist-1"}
        assert all(frame_is_done(f["path"], 32, 32, ("color",)) for f in frames)
        assert len(seen) == 10 and all(len(h) == 1 for h in seen.values())
        assert temp_files(folder) == []
        assert {w["id"] for w in c.workers()} == {"dist-0", "dist-1"}
    finally:
        for w in workers:
            w.stop()
        svc.stop()
    wait_for(lambda: all(w.proc.poll() is not None for w in workers), 10, "workers stopped")


def test_priority_redis_queue_hands_out_higher_priority_first(redis_queue):
    """PriorityRedisHuey behind ChunkQueue: higher priority first, FIFO within a priority."""
    from service.queue import ChunkQueue

    url, name = redis_queue
    queue = ChunkQueue(url, name)
    taken = []
    queue.bind(taken.append)
    try:
        for job_id, priority in (("j1", 0), ("j2", 0), ("j3", 5), ("j4", -1), ("j5", 5)):
            queue.put(job_id, 1, priority)
        assert queue.size() == 5
        while queue.run_next(timeout=0):
            pass
        assert [m.job_id for m in taken] == ["j3", "j5", "j1", "j2", "j4"]
        queue.put("j6", 1, 0, delay=0.5)              # a delayed retry waits in the schedule
        start = time.monotonic()
        while len(taken) < 6 and time.monotonic() - start < 10:
            queue.run_next(timeout=0.1)
        assert taken[-1].job_id == "j6" and time.monotonic() - start >= 0.45
    finally:
        queue.flush()
        queue.close()
