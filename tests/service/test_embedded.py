"""Embedded service end to end (SQLite queue and state, 2 local workers, real renderer):
output equal to `hdjade record`, crash recovery, cancel, bad jobs."""

from __future__ import annotations

import json
import os
import signal
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from delegate.io.exr import read_exr
from delegate.record import frame_is_done
from service.client import ServiceClientError

from .conftest import (
    LEASE_S,
    REAPER_S,
    FileWatch,
    record_reference,
    rendering_worker,
    submit,
    temp_files,
    wait_for,
)

pytestmark = [pytest.mark.service, pytest.mark.slow, pytest.mark.timeout(180)]
# Bigger frames where a test must hit a frame in flight (~0.1 s each on llvmpipe).
SLOW_FRAME = {"width": 64, "height": 64, "settings": {"pixelSamples": "2"}}


def _events(client, job_id, kind=None):
    return [e for e in client.log(job_id, tail=1000) if kind is None or e["kind"] == kind]


def _assert_written_once(seen: dict, folder: Path, count: int):
    assert len(seen) == count, sorted(seen)
    rewritten = {name: h for name, h in seen.items() if len(h) != 1}
    assert not rewritten, f"frames written more than once: {rewritten}"
    assert temp_files(folder) == []


def test_eight_frames_on_two_workers_equal_record(embedded, shot_dir, tmp_path):
    embedded.wait_healthy(2)
    watch = FileWatch(shot_dir / "e2e")
    job_id = submit(embedded.client, shot_dir, "shot.usda", "e2e/shot.####.exr", "1:8", chunk=2)
    job = embedded.client.wait(job_id, timeout=60, poll_s=0.1)
    seen = watch.stop()
    assert job["state"] == "done", embedded.log()
    frames = embedded.client.frames(job_id)
    assert [f["state"] for f in frames] == ["done"] * 8
    assert len({f["worker"] for f in frames}) == 2, "both workers should have taken chunks"
    _assert_written_once(seen, shot_dir / "e2e", 8)

    reference = record_reference(shot_dir, "shot.usda", tmp_path / "ref", "1:8")
    for i in range(1, 9):
        name = f"shot.{i:04d}.exr"
        got, header = read_exr(shot_dir / "e2e" / name)
        want, _ = read_exr(reference / name)
        assert frame_is_done(str(shot_dir / "e2e" / name), 32, 32, ("color",))
        assert header["timeCode"] == float(i)
        assert sorted(got) == sorted(want)
        for channel in want:
            np.testing.assert_array_equal(got[channel], want[channel], err_msg=f"{name} {channel}")


def test_kill_render_server_mid_frame_resumes(embedded, shot_dir):
    embedded.wait_healthy(2)
    folder = shot_dir / "crash-render"
    watch = FileWatch(folder)
    job_id = submit(embedded.client, shot_dir, "long.usda", "crash-render/f.####.exr", "1:16",
                    chunk=8, **SLOW_FRAME)
    wait_for(lambda: embedded.client.job(job_id, frames=False)["frames_done"] >= 2, 60,
             "two frames done")
    worker, _ = wait_for(lambda: rendering_worker(embedded, job_id), 30, "a frame in flight")
    os.kill(worker["render_pid"], signal.SIGKILL)
    killed_at = time.time()

    job = embedded.client.wait(job_id, timeout=90, poll_s=0.1)
    seen = watch.stop()
    assert job["state"] == "done", embedded.log()
    _assert_written_once(seen, folder, 16)
    retries = _events(embedded.client, job_id, "retry")
    assert any("SIGKILL" in e["message"] for e in retries), [e["message"] for e in retries]
    # The worker saw the crash at once: no lease wait.
    assert min(e["ts"] for e in retries) - killed_at < 2.0
    frames = embedded.client.frames(job_id)
    assert all(f["state"] == "done" for f in frames)


def test_kill_worker_mid_chunk_is_requeued_by_its_supervisor(embedded, shot_dir):
    embedded.wait_healthy(2)
    folder = shot_dir / "crash-worker"
    folder.mkdir()
    # What an EXR writer killed mid-write leaves (delegate/io/exr.py's mkstemp naming).
    (folder / ".f.0012.k1lled00.tmp.exr").write_bytes(b"partial")
    watch = FileWatch(folder)
    job_id = submit(embedded.client, shot_dir, "long.usda", "crash-worker/f.####.exr", "1:16",
                    chunk=8, **SLOW_FRAME)
    wait_for(lambda: embedded.client.job(job_id, frames=False)["frames_done"] >= 1, 60,
             "a frame done")
    worker, _frame = wait_for(lambda: rendering_worker(embedded, job_id), 30,
                              "a frame in flight")
    os.kill(worker["pid"], signal.SIGKILL)
    killed_at = time.time()

    job = embedded.client.wait(job_id, timeout=90, poll_s=0.1)
    seen = watch.stop()
    assert job["state"] == "done", embedded.log()
    _assert_written_once(seen, folder, 16)
    # `serve` saw its local worker exit and re-queued the chunk at once (no lease wait;
    # tests/service/hostile/test_failures.py shows it with a 60 s lease).
    requeued = [e for e in _events(embedded.client, job_id, "retry")
                if "exited with signal SIGKILL" in e["message"]]
    assert requeued, _events(embedded.client, job_id)
    assert requeued[0]["ts"] - killed_at <= 2.0 < LEASE_S + REAPER_S
    # Its render server died with it (PR_SET_PDEATHSIG), so no orphan writes frames.
    wait_for(lambda: _gone(worker["render_pid"]), 5, "the orphaned render server to die")


def test_cancel_stops_further_frames(embedded, shot_dir):
    embedded.wait_healthy(2)
    folder = shot_dir / "cancel"
    job_id = submit(embedded.client, shot_dir, "long.usda", "cancel/f.####.exr", "1:48",
                    chunk=4, **SLOW_FRAME)
    wait_for(lambda: embedded.client.job(job_id, frames=False)["frames_done"] >= 2, 60,
             "two frames done")
    assert embedded.client.cancel(job_id) == "canceled"
    wait_for(lambda: _live_pids(embedded.client, "idle") == _live_pids(embedded.client), 10,
             "workers idle again")
    settled = sorted(p.name for p in folder.glob("*.exr"))
    time.sleep(1.0)
    assert sorted(p.name for p in folder.glob("*.exr")) == settled, "frames after cancel"
    job = embedded.client.job(job_id)
    assert job["state"] == "canceled"
    done = [f for f in job["frames"] if f["state"] == "done"]
    assert len(done) == len(settled) < 48
    assert {f["state"] for f in job["frames"]} <= {"done", "canceled"}
    assert temp_files(folder) == []


def test_bad_jobs_fail_clearly_and_leave_others_alone(embedded, shot_dir):
    embedded.wait_healthy(2)
    c = embedded.client
    pids = _live_pids(c)
    good = submit(c, shot_dir, "long.usda", "good/f.####.exr", "1:12", chunk=2)

    def rejected(usd, out, frames, **kw):
        with pytest.raises(ServiceClientError) as info:
            c.submit(usd, out, frames, **kw)
        return info.value

    e = rejected(str(shot_dir / "missing.usda"), str(shot_dir / "bad/f.####.exr"), "1:2")
    assert e.status == 422 and "missing.usda" in str(e) and "no such file" in str(e)
    e = rejected(str(shot_dir / "shot.usda"), str(shot_dir / "bad/f.####.exr"), "1:x")
    assert e.status == 422 and "'1:x'" in str(e)
    e = rejected(str(shot_dir / "shot.usda"), "/tmp/elsewhere/f.####.exr", "1:2")
    assert e.status == 403 and "/tmp/elsewhere/f.####.exr" in str(e)
    e = rejected("../../etc/hosts", str(shot_dir / "bad/f.####.exr"), "1:2")
    assert e.status == 403 and "../../etc/hosts" in str(e)
    e = rejected(str(shot_dir / "shot.usda"), str(shot_dir / "bad/f.####.exr"), "1:2",
                 settings={"noSuchSetting": "1"})
    assert e.status == 422 and "noSuchSetting" in str(e)

    broken = submit(c, shot_dir, "broken.usda", "bad/b.####.exr", "1:4", chunk=1)
    no_cam = submit(c, shot_dir, "shot.usda", "bad/c.####.exr", "1:4", chunk=1,
                    camera="/World/no_such_cam")
    for job_id, needle in ((broken, "broken.usda"), (no_cam, "no_such_cam")):
        job = c.wait(job_id, timeout=60, poll_s=0.1)
        assert job["state"] == "failed", job
        assert needle in job["error"] and "\n" not in job["error"], job["error"]
        assert {f["state"] for f in c.frames(job_id)} == {"failed"}
    assert c.wait(good, timeout=60, poll_s=0.1)["state"] == "done"
    assert _live_pids(c) == pids, "a bad job disturbed a worker"
    assert not (shot_dir / "bad").exists() or not list((shot_dir / "bad").glob("*.exr"))


def test_events_stream_reports_progress(embedded, shot_dir):
    embedded.wait_healthy(2)
    job_id = submit(embedded.client, shot_dir, "shot.usda", "sse/f.####.exr", "1:4", chunk=2)
    request = urllib.request.Request(f"{embedded.url}/api/events?job={job_id}&after=0")
    kinds = []
    with urllib.request.urlopen(request, timeout=60) as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        for raw in stream:
            line = raw.decode().strip()
            if line.startswith("data: "):
                event = json.loads(line[6:])
                assert event["job_id"] == job_id
                kinds.append(event["kind"])
                if event["kind"] == "done":
                    break
    assert kinds[0] == "submitted" and kinds.count("frame") == 4 and kinds[-1] == "done"


def _live_pids(client, *states) -> list[int]:
    """Workers that sent a heartbeat lately (a killed one keeps its last row for a while)."""
    now = time.time()
    return sorted(w["pid"] for w in client.workers()
                  if w["state"] in (states or ("idle", "busy")) and now - w["last_seen"] < 3.0)


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line for line in f)
    except FileNotFoundError:
        return True
