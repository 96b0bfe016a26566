"""One job's frames never touched by another: a failed load (2), stale, canceled or frozen
attempts (3), files in the output root that are not the job's frames (6), a worker's
environment (settings precedence): failures of issue 13, reproduced and held.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from delegate.frame import Frame
from delegate.io.exr import exr_file, write_exr
from service import views
from service.config import ServiceConfig
from service.db import Database
from service.errors import LeaseLost
from service.jobs import Jobs
from service.leases import Leases
from service.outputs import OutputFolder
from service.queue import ChunkQueue

from ..conftest import (
    FileWatch,
    ServiceProcess,
    job_body,
    rendering_worker,
    submit,
    temp_files,
    wait_for,
)
from .conftest import LONG_FRAME, SLOW_FRAME, post_json

pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]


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


# === 3. a job marked done could hold another job's pixels =============================
def _frame(job: str, value: float, size: int = 16) -> Frame:
    color = np.full((size, size, 4), value, np.float32)
    return Frame(size, size, {"color": color}, {"hdjade:job": job}, {})


def test_3_a_stale_holder_never_renames_its_file_over_the_new_holders(tmp_path):
    (tmp_path / "shot.usda").write_text("#usda 1.0\n")
    config = ServiceConfig(data_dir=str(tmp_path / "data"), input_roots=(str(tmp_path),),
                           output_roots=(str(tmp_path / "renders"),), lease_s=30,
                           heartbeat_s=1).validate()
    db = Database(config.resolved_db_url).create_all()
    queue = ChunkQueue(config.resolved_queue_url)
    taken = []
    queue.bind(taken.append)
    try:
        jobs = Jobs(config, db, queue)
        job_id = jobs.submit(jobs.validate({"usd_path": str(tmp_path / "shot.usda"),
                                            "output_pattern": str(tmp_path / "renders/fence/f.####.exr"),
                                            "frames": "1"}))
        assert queue.run_next(timeout=0)
        stale = Leases(db, queue, "frozen", 30, 3)
        plan = stale.claim(taken.pop())
        stale.frame_started(plan.lease, plan.frames[0])
        folder = tmp_path / "renders/fence"
        out = OutputFolder.open(str(folder), config.roots("output"))
        old_temp = out.temp_name("f.0001.exr", plan.lease.token)
        out.write_temp(old_temp, exr_file(_frame(job_id, 0.25)))   # rendered, then frozen
        # The lease expires; the reaper re-queues the chunk; another worker renders it.
        assert Leases(db, queue, "reaper", 30, 3).reap(now=time.time() + 60) == 1
        assert queue.run_next(timeout=0)
        fresh = Leases(db, queue, "fresh", 30, 3)
        new = fresh.claim(taken.pop())
        fresh.frame_started(new.lease, new.frames[0])
        new_temp = out.temp_name("f.0001.exr", new.lease.token)
        assert new_temp != old_temp                                # per-attempt names
        out.write_temp(new_temp, exr_file(_frame(job_id, 0.75)))
        fresh.frame_done(new.lease, new.frames[0], {"wall_ms": 1},
                         publish=lambda: out.replace(new_temp, "f.0001.exr"))
        published = (folder / "f.0001.exr").read_bytes()
        inode = (folder / "f.0001.exr").stat().st_ino
        # The frozen worker wakes up and tries to publish its frame.
        with pytest.raises(LeaseLost):
            stale.frame_done(plan.lease, plan.frames[0], {"wall_ms": 1},
                             publish=lambda: out.replace(old_temp, "f.0001.exr"))
        assert (folder / "f.0001.exr").read_bytes() == published
        assert (folder / "f.0001.exr").stat().st_ino == inode
        out.close()
        assert views.get_job(db, job_id)["frames"][0]["worker"] == "fresh"
    finally:
        queue.close()
        db.dispose()


def test_3_cancel_abandons_the_frame_in_flight_and_a_resubmit_cannot_take_other_frames(
        embedded, shot_dir):
    embedded.wait_healthy(2)
    c = embedded.client
    done = submit(c, shot_dir, "shot.usda", "fence-b/f.####.exr", "1:4", chunk=4)
    assert c.wait(done, timeout=60, poll_s=0.1)["state"] == "done"
    b_folder = shot_dir / "fence-b"
    b_files = {p.name: (p.read_bytes(), p.stat().st_ino) for p in b_folder.glob("*.exr")}
    a_folder = shot_dir / "fence-a"
    watch = FileWatch(a_folder)
    job = submit(c, shot_dir, "long.usda", "fence-a/f.####.exr", "1:48", chunk=48, **LONG_FRAME)
    wait_for(lambda: c.job(job, frames=False)["frames_done"] >= 1, 60, "a frame done")
    _worker, in_flight = wait_for(lambda: rendering_worker(embedded, job), 30, "a frame in flight")
    started = time.time()
    assert c.cancel(job) == "canceled"
    # 12: cancel no longer waits for the frame in flight: the worker drops it.
    wait_for(lambda: not any(w["chunk_id"] for w in c.workers()), 5, "workers free")
    stopped_in = time.time() - started
    time.sleep(1.0)
    seen = watch.stop()
    frames = c.frames(job)
    done_names = {Path(f["path"]).name for f in frames if f["state"] == "done"}
    assert set(seen) == done_names, "only recorded frames exist"
    assert Path(in_flight["path"]).name not in seen, "the abandoned frame was published"
    assert all(len(h) == 1 for h in seen.values())
    assert temp_files(a_folder) == []
    wall = [f["wall_ms"] for f in frames if f["wall_ms"]]
    print(f"cancel stopped in {stopped_in:.2f} s; frames {np.median(wall):.0f} ms")
    assert stopped_in < min(1.5, 0.8 * np.median(wall) / 1e3), \
        f"cancel took {stopped_in:.2f} s; a frame takes {np.median(wall):.0f} ms"
    # Resubmitting the canceled job's options to the other job's output is refused.
    with pytest.raises(Exception) as refused:
        submit(c, shot_dir, "long.usda", "fence-b/f.####.exr", "1:4", chunk=4, **SLOW_FRAME)
    assert refused.value.status == 409 and f"a frame of job {done}" in str(refused.value)
    assert {p.name: (p.read_bytes(), p.stat().st_ino) for p in b_folder.glob("*.exr")} == b_files
    assert c.job(done, frames=False)["state"] == "done"


def test_3_a_frozen_worker_past_its_lease_never_replaces_the_new_frame(shot_dir, tmp_path):
    svc = ServiceProcess(shot_dir, workers=2, data_dir=tmp_path / "data")
    try:
        for attempt in range(3):  # a freeze inside a database write blocks the takeover:
            if _freeze_and_take_over(svc, shot_dir, f"frozen-{attempt}"):  # freeze again
                return
        pytest.fail("no takeover after three freezes:\n" + svc.log())
    finally:
        svc.stop()


def _freeze_and_take_over(svc, shot_dir: Path, name: str) -> bool:
    c = svc.client
    svc.wait_healthy(2)
    folder = shot_dir / name
    watch = FileWatch(folder)
    job = submit(c, shot_dir, "long.usda", f"{name}/f.####.exr", "1:6", chunk=6, **SLOW_FRAME)
    wait_for(lambda: c.job(job, frames=False)["frames_done"] >= 1, 60, "a frame done")
    frozen, frame = wait_for(lambda: rendering_worker(svc, job), 30, "a frame in flight")
    os.kill(frozen["pid"], signal.SIGSTOP)
    try:
        target = Path(frame["path"])

        def taken_over():
            f = next(x for x in c.frames(job) if x["index"] == frame["index"])
            return f["state"] == "done" and f["worker"] != frozen["id"]
        try:
            wait_for(taken_over, 30, "another worker to render the frozen worker's frame")
        except AssertionError:
            return False
        published = (target.read_bytes(), target.stat().st_ino)
    finally:
        os.kill(frozen["pid"], signal.SIGCONT)
    assert c.wait(job, timeout=90, poll_s=0.1)["state"] == "done", svc.log()
    # The frozen worker wakes with its frame rendered: its publish is refused.
    wait_for(lambda: any(w["id"] == frozen["id"] and w["state"] == "idle"
                         and time.time() - w["last_seen"] < 2 for w in c.workers()),
             30, "the frozen worker back and idle")
    time.sleep(1.0)
    seen = watch.stop()
    assert (target.read_bytes(), target.stat().st_ino) == published
    assert len(seen[target.name]) == 1, seen[target.name]
    assert temp_files(folder) == []
    retries = [e for e in c.log(job, 200) if e["kind"] == "retry"]
    assert any("lease expired" in e["message"] for e in retries), retries
    return True


# === 6. any file inside the output root could be overwritten with an EXR ==============
def test_6_outputs_never_replace_a_file_that_is_not_this_jobs_frame(api, tmp_path):
    client = api()
    renders = tmp_path / "renders"
    (renders / "scene.usda").write_text("#usda 1.0\n")
    (renders / "notes.txt").write_text("do not overwrite")
    write_exr(renders / "plate.exr", _frame("", 0.5))          # an EXR, not our frame
    (renders / "seq").mkdir()
    write_exr(renders / "seq/f.0002.exr", _frame("", 0.5))     # one frame name taken
    (renders / "other").mkdir()
    write_exr(renders / "other/f.0001.exr", _frame("0123456789ab", 0.5))  # another job's
    os.symlink(tmp_path / "shot.usda", renders / "link.exr")
    before = {p: p.read_bytes() for p in renders.rglob("*") if p.is_file()}
    (tmp_path / "data/thumbs").mkdir(parents=True, exist_ok=True)
    cases = [("renders/notes.txt", None, 422, "must be a file name ending in .exr"),
             ("renders/scene.usda", None, 422, "ending in .exr"),
             ("data/f.exr", None, 403, "outside the allowed roots"),
             ("renders/plate.exr", None, 409, "not a frame written by this service"),
             ("renders/link.exr", None, 409, "not a frame written by this service"),
             ("renders/seq/f.####.exr", "1:3", 409, "seq/f.0002.exr exists and is not a frame"),
             ("renders/other/f.####.exr", "1:2", 409, "a frame of job 0123456789ab")]
    for output, frames, status, needle in cases:
        r = post_json(client, job_body(tmp_path, output_pattern=str(tmp_path / output), frames=frames))
        assert r.status_code == status and needle in r.json()["detail"], (output, r.text)
    assert client.get("/api/jobs").json() == []
    assert {p: p.read_bytes() for p in renders.rglob("*") if p.is_file()} == before
    # Two live jobs cannot claim the same file, whatever the padding of their patterns.
    assert post_json(client, job_body(tmp_path, output_pattern=str(renders / "new/f.####.exr"),
                              frames="1:4")).status_code == 201
    r = post_json(client, job_body(tmp_path, output_pattern=str(renders / "new/f.####.exr"),
                           frames="4:6"))
    assert r.status_code == 409 and "f.0004.exr is claimed by live job" in r.json()["detail"]
    # A data folder inside the output root: its database and folders are not outputs.
    inner = api(data_dir=str(renders / "svc"))
    assert (renders / "svc/state.db").is_file()
    state = (renders / "svc/state.db").stat().st_size
    for output, needle in (("svc/state.db", "ending in .exr"),
                           ("svc/thumbs/t.####.exr", "service's own folders")):
        r = post_json(inner, job_body(tmp_path, output_pattern=str(renders / output)))
        assert r.status_code == 422 and needle in r.json()["detail"], r.text
    assert (renders / "svc/state.db").stat().st_size >= state


def test_6_a_file_appearing_after_submit_is_not_replaced(stepped):
    job_id = stepped.submit(stepped.shot, "late/f.####.exr", "1:3", chunk=3)
    late = stepped.renders / "late"
    late.mkdir()
    (late / "f.0002.exr").write_text("notes saved under a frame's name")
    (stepped.outside / "target.txt").write_text("outside")
    os.symlink(stepped.outside / "target.txt", late / "f.0003.exr")
    while stepped.step():
        pass
    job = stepped.job(job_id)
    assert job["state"] == "failed"
    assert "f.0002.exr exists and is not a frame written by this service; not replacing it" \
        in job["error"]
    assert [f["state"] for f in job["frames"]] == ["done", "failed", "failed"]
    assert (late / "f.0002.exr").read_text() == "notes saved under a frame's name"
    assert (stepped.outside / "target.txt").read_text() == "outside"
    assert os.path.islink(late / "f.0003.exr")
    with OutputFolder.open(str(late), stepped.config.roots("output")) as out:
        assert out.owner("f.0001.exr").job_id == job_id        # the frame names its job


# === settings precedence: a worker's environment never changes a job's frames =========
def test_a_workers_environment_never_changes_a_jobs_frames(farm, monkeypatch):
    from delegate.record import frame_is_done
    monkeypatch.setenv("HDJADE_SET", "width=40;height=40;pixelSamples=3")
    farm.worker.server.close()  # the render server inherits the environment when started
    job = farm.job(farm.submit(farm.shot, "env/f.####.exr", "1"))
    assert job["state"] == "done"
    path = job["frames"][0]["path"]
    assert frame_is_done(path, 32, 32, ("color",))          # the job's 32², not 40²
    from delegate.io.exr import read_exr
    settings = json.loads(read_exr(path)[1]["hdjade:settings"])
    assert settings["pixelSamples"] == 1 and settings["width"] == 32
    # The submitter's environment is part of the job, below its flags.
    job = farm.job(farm.submit(farm.shot, "env2/f.####.exr", "1",
                               environment=[("pixelSamples", "2"), ("width", "48")]))
    settings = json.loads(read_exr(job["frames"][0]["path"])[1]["hdjade:settings"])
    assert (settings["pixelSamples"], settings["width"]) == (1, 32)  # flags win
    job = farm.job(farm.submit(farm.shot, "env3/f.####.exr", "1", environment=[
        ("cubeFaceSize", "4")]))
    assert json.loads(read_exr(job["frames"][0]["path"])[1]["hdjade:settings"])[
        "cubeFaceSize"] == 8                                  # FAST_OPTIONS sets 8 by --set
