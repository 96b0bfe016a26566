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
import time
import tracemalloc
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

from .conftest import (FAST_OPTIONS, FileWatch, ServiceProcess, job_body, refused_bind,
                       rendering_worker, submit, temp_files, wait_for)

pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]
SLOW_FRAME = {"width": 96, "height": 96, "settings": {"pixelSamples": "3"}}
# a frame several cancel polls long (~1.4 s here; the vertex glow made the old 384², 5²
# samples frame 0.35 s, within one 0.25 s poll of the cancel bound)
LONG_FRAME = {"width": 768, "height": 768, "settings": {"pixelSamples": "7"}}
MiB = 2**20


def _post(client, body, **headers):
    """JSON as a client sends it: lone surrogates travel as \\udXXX escapes."""
    return client.post("/api/jobs", content=json.dumps(body),
                       headers={"content-type": "application/json", **headers})


# --- a worker in-process: immediate mode (renders at submit) or stepped by hand -------
class Farm:
    """``inside`` is an input root (with the shot), ``outside`` is not a root of anything,
    ``renders`` is the output root."""

    def __init__(self, tmp_path: Path, shot_dir: Path, stepped: bool = False,
                 renders: Path | None = None):
        self.inside, self.outside = tmp_path / "in", tmp_path / "out"
        self.renders = renders or tmp_path / "renders"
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
    assert _post(client, job_body(tmp_path, frames="1:2")).status_code == 201  # warm imports
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        r = _post(client, job_body(tmp_path, frames=spec, output_pattern=str(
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
    r = _post(client, job_body(tmp_path, **{field: value}))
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
    job_id = _post(client, job_body(tmp_path)).json()["id"]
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
    from sqlalchemy import update

    from service.db import Frame
    with client.db.session() as s:  # a done frame whose file is now a link out of the root
        s.execute(update(Frame).where(Frame.job_id == job_id, Frame.index == 0)
                  .values(state="done", path="/etc/passwd"))
    r = client.get(f"/api/jobs/{job_id}/frames/0/thumbnail")
    assert r.status_code == 404 and "moved out of the output roots" in r.json()["detail"]


def test_10_a_surrogate_stored_by_an_earlier_version_never_breaks_a_page(api, tmp_path):
    client = api()
    job_id = _post(client, job_body(tmp_path)).json()["id"]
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
    assert _post(client, job_body(tmp_path, name="a\x00b")).status_code == 422
    assert _post(client, job_body(tmp_path, output_pattern=str(tmp_path / "renders/\ud800.####.exr"))
                 ).status_code == 422
    job_id = _post(client, job_body(tmp_path)).json()["id"]
    assert client.get(f"/api/jobs/{job_id}/frames/{2**31}/thumbnail").status_code == 422
    assert client.get(f"/api/jobs/{job_id}/frames/3/thumbnail").status_code == 404
    assert client.get(f"/api/events?job={job_id}&after={2**31}").status_code == 422
    assert client.get("/api/jobs/%00").status_code == 404


# === 12. values the renderer rejects were accepted at submit ==========================
@pytest.mark.parametrize("changes, field, needle", [
    ({"width": 0}, "width", "0 not in [16, 2147483647]"),
    ({"width": 3_000_000_000}, "width", "3000000000 not in [16, 2147483647]"),
    ({"height": 8}, "height", "8 not in [16, 2147483647]"),
    ({"width": 10**30}, "width", "not in [16, 2147483647]"),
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
    r = _post(client, job_body(tmp_path, **changes))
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
            f = [x for x in c.frames(job) if x["index"] == frame["index"]][0]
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


# === 4. reads outside the input roots =================================================
def _scene_depending_on(folder: Path, target: Path, kind: str, shot: Path) -> Path:
    """A copy of the shot that also depends on ``target``'s layer or asset by ``kind``."""
    from pxr import Sdf
    extra = target / "extra.usda"
    if not extra.exists():
        layer = Sdf.Layer.CreateNew(str(extra))
        prim = Sdf.CreatePrimInLayer(layer, "/Extra")
        prim.specifier, prim.typeName = Sdf.SpecifierDef, "Sphere"
        layer.Save()
        (target / "tex.png").write_bytes(b"\x89PNG not read")
    path = folder / f"{kind}-{target.name}.usda"
    layer = Sdf.Layer.CreateNew(str(path))
    layer.subLayerPaths.append(str(shot))
    rel = os.path.relpath(extra, folder)
    if kind == "sublayer":
        layer.subLayerPaths.append(rel)
    prim = Sdf.CreatePrimInLayer(layer, "/World/dep")
    prim.specifier = Sdf.SpecifierOver if kind in ("texture", "clip") else Sdf.SpecifierDef
    if kind == "reference":
        prim.referenceList.Prepend(Sdf.Reference(rel, "/Extra"))
    elif kind == "payload":
        prim.payloadList.Prepend(Sdf.Payload(rel, "/Extra"))
    elif kind == "texture":
        prim.typeName = "Shader"
        Sdf.AttributeSpec(prim, "inputs:file", Sdf.ValueTypeNames.Asset).default = \
            Sdf.AssetPath(os.path.relpath(target / "tex.png", folder))
    elif kind == "clip":
        prim.SetInfo("clips", {"default": {"assetPaths": Sdf.AssetPathArray([Sdf.AssetPath(rel)]),
                                           "primPath": "/Extra"}})
    layer.Save()
    return path


@pytest.mark.parametrize("kind", ["sublayer", "reference", "payload", "texture", "clip"])
def test_4_every_layer_and_asset_a_stage_resolves_is_confined(farm, kind):
    outside = _scene_depending_on(farm.inside, farm.outside, kind, farm.shot)
    job = farm.job(farm.submit(outside, f"read-{kind}/f.####.exr"))
    assert job["state"] == "failed"
    named = "tex.png" if kind == "texture" else "extra.usda"
    assert f"{farm.outside / named}" in job["error"] and "outside the allowed roots" in job["error"]
    assert not (farm.renders / f"read-{kind}").exists() or \
        not list((farm.renders / f"read-{kind}").iterdir())
    assert farm.events(job["id"], "retry") == []           # a user error: no retry
    # The same scene depending on a file inside the roots renders.
    inside_dir = farm.inside / "deps"
    inside_dir.mkdir(exist_ok=True)
    ok = _scene_depending_on(farm.inside, inside_dir, kind, farm.shot)
    assert farm.job(farm.submit(ok, f"read-{kind}-ok/f.####.exr"))["state"] == "done"


# === 5. writes outside the root after submit ==========================================
def test_5_a_folder_swapped_for_a_symlink_after_submit_is_never_followed(stepped):
    (stepped.renders / "swap").mkdir()
    (stepped.renders / "deep/a/b").mkdir(parents=True)
    last = stepped.submit(stepped.shot, "swap/f.####.exr", "1:2")
    deep = stepped.submit(stepped.shot, "deep/a/b/f.####.exr", "1:2")
    # Accepted (real folders inside the root); then swapped for links to the outside.
    os.rename(stepped.renders / "swap", stepped.renders / "swap-was")
    os.symlink(stepped.outside, stepped.renders / "swap")
    os.rename(stepped.renders / "deep/a", stepped.renders / "deep/a-was")
    (stepped.outside / "b").mkdir()
    os.symlink(stepped.outside, stepped.renders / "deep/a")
    while stepped.step():
        pass
    for job_id, link in ((last, "'swap'"), (deep, "'a'")):
        job = stepped.job(job_id)
        assert job["state"] == "failed", job
        assert f"{link} is a symbolic link" in job["error"]
    assert [p for p in stepped.outside.rglob("*") if p.is_file()] == []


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
        r = _post(client, job_body(tmp_path, output_pattern=str(tmp_path / output), frames=frames))
        assert r.status_code == status and needle in r.json()["detail"], (output, r.text)
    assert client.get("/api/jobs").json() == []
    assert {p: p.read_bytes() for p in renders.rglob("*") if p.is_file()} == before
    # Two live jobs cannot claim the same file, whatever the padding of their patterns.
    assert _post(client, job_body(tmp_path, output_pattern=str(renders / "new/f.####.exr"),
                              frames="1:4")).status_code == 201
    r = _post(client, job_body(tmp_path, output_pattern=str(renders / "new/f.####.exr"),
                           frames="4:6"))
    assert r.status_code == 409 and "f.0004.exr is claimed by live job" in r.json()["detail"]
    # A data folder inside the output root: its database and folders are not outputs.
    inner = api(data_dir=str(renders / "svc"))
    assert (renders / "svc/state.db").is_file()
    state = (renders / "svc/state.db").stat().st_size
    for output, needle in (("svc/state.db", "ending in .exr"),
                           ("svc/thumbs/t.####.exr", "service's own folders")):
        r = _post(inner, job_body(tmp_path, output_pattern=str(renders / output)))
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


# === 7. public binds, Host headers, frame and content policies ========================
def test_7_an_empty_host_binds_every_interface_and_needs_a_token(tmp_path):
    with pytest.raises(ConfigError, match="every interface"):
        ServiceConfig(host="").validate()
    assert ServiceConfig(host="", token="t").validate().is_loopback is False
    assert refused_bind(tmp_path, "").endswith(
        "binding to every interface (empty host) needs a token (--token or HDJADE_TOKEN)")


def test_7_host_allow_list_and_security_headers(api, tmp_path):
    client = api()
    for host, status in (("127.0.0.1:8642", 200), ("localhost", 200), ("[::1]:8642", 200),
                         ("evil.example", 400), ("evil.example:8642", 400), ("", 400)):
        r = client.get("/api/jobs", headers={"host": host})
        assert r.status_code == status, (host, r.text)
    assert "Host header not allowed" in client.get(
        "/", headers={"host": "rebound.example"}).json()["detail"]
    named = api(allowed_hosts=("farm.example",), host="0.0.0.0", token="t")
    assert named.get("/healthz", headers={"host": "farm.example"}).status_code == 200
    assert named.get("/healthz", headers={"host": "evil.example"}).status_code == 400
    for path in ("/", "/api/jobs", "/healthz", "/monitor/monitor.js"):
        h = client.get(path).headers
        assert h["x-frame-options"] == "DENY" and h["x-content-type-options"] == "nosniff"
        assert "frame-ancestors 'none'" in h["content-security-policy"]
        assert "script-src 'self'" in h["content-security-policy"]
    assert client.get("/docs").headers["content-security-policy"] == "frame-ancestors 'none'"


# === 8. idle connections were never closed; bodies were unlimited ====================
def _open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def _closed_by_server(sock: socket.socket) -> bool:
    sock.setblocking(False)
    try:
        return sock.recv(1) == b""
    except BlockingIOError:
        return False
    except ConnectionError:
        return True


def test_8_idle_connections_are_closed_and_bodies_are_bounded(shot_dir, tmp_path):
    svc = ServiceProcess(shot_dir, workers=0, data_dir=tmp_path / "data",
                         extra=["--http-timeout", "1", "--max-connections", "64"])
    idle = []
    try:
        pid = svc.proc.pid
        baseline = _open_fds(pid)
        for _ in range(300):  # 1,224 of these once exhausted 1,024 descriptors
            idle.append(socket.create_connection(("127.0.0.1", svc.port)))
        time.sleep(0.3)
        assert _open_fds(pid) < baseline + 64 + 8, "connections beyond the cap are closed"
        t0 = time.monotonic()
        assert svc.client.healthy()                            # answered meanwhile
        assert time.monotonic() - t0 < 1.0
        slow = socket.create_connection(("127.0.0.1", svc.port))
        slow.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        for _ in range(8):  # slowloris: a header byte every 0.3 s never completes
            time.sleep(0.3)
            try:
                slow.sendall(b"X")
            except OSError:
                break
        wait_for(lambda: all(_closed_by_server(s) for s in idle + [slow]), 5,
                 "the server to close idle and slow connections")
        assert _open_fds(pid) <= baseline + 2
        # Bodies: over the limit → 413 before reading; no length → 411; 1 MB camera → 413.
        import http.client
        conn = http.client.HTTPConnection("127.0.0.1", svc.port, timeout=10)
        conn.request("POST", "/api/jobs", body=b"{" + b" " * (2 * MiB) + b"}",
                     headers={"Content-Type": "application/json"})
        assert conn.getresponse().status == 413     # drained first: the client sees the 413
        conn.close()
        conn = http.client.HTTPConnection("127.0.0.1", svc.port, timeout=10)
        conn.putrequest("POST", "/api/jobs")        # far over the limit: refused unread
        conn.putheader("Content-Type", "application/json")
        conn.putheader("Content-Length", str(400 * MiB))
        conn.endheaders()
        assert conn.getresponse().status == 413
        conn.close()
        conn = http.client.HTTPConnection("127.0.0.1", svc.port, timeout=10)
        conn.putrequest("POST", "/api/jobs")
        conn.putheader("Transfer-Encoding", "chunked")
        conn.endheaders()
        assert conn.getresponse().status == 411
        conn.close()
        with pytest.raises(Exception) as big:
            submit(svc.client, shot_dir, "shot.usda", "big/f.####.exr", "1", camera="c" * MiB)
        assert big.value.status == 413
        assert svc.client.healthy()
        assert svc.log_path.stat().st_size < 20_000, svc.log()[-2000:]
    finally:
        for s in idle:
            s.close()
        svc.stop()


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
    r = _post(client, job_body(tmp_path), **{"Idempotency-Key": "k" * 16})
    assert r.status_code == 507, r.text
    assert "no job was created" in r.json()["detail"]
    monkeypatch.undo()
    event.remove(engine, "before_cursor_execute", note)
    assert client.get("/api/jobs").json() == []
    # The client retries with the same key: one job, whatever number of tries.
    first = _post(client, job_body(tmp_path), **{"Idempotency-Key": "k" * 16})
    again = _post(client, job_body(tmp_path), **{"Idempotency-Key": "k" * 16})
    assert (first.status_code, again.status_code) == (201, 200)
    assert first.json()["id"] == again.json()["id"]
    assert len(client.get("/api/jobs").json()) == 1


def test_11_a_queue_failure_after_the_commit_still_answers_the_created_job(api, tmp_path,
                                                                          monkeypatch):
    client = api()

    def down(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(client.queue, "put", down)
    r = _post(client, job_body(tmp_path))
    assert r.status_code == 201, r.text
    monkeypatch.undo()
    assert client.queue.size() == 0
    leases = Leases(client.db, client.queue, "reaper", 30, 3)
    assert leases.reconcile(grace_s=0.0) == 2 and client.queue.size() == 2  # 2 chunks back


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs (real ENOSPC), where this machine lets us mount one."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)],
                          capture_output=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({made.stderr.decode().strip()}); the "
                    "injected disk-full tests cover the same paths")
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
    r = _post(client, job_body(tmp_path))
    assert r.status_code == 507 and "no job was created" in r.json()["detail"], r.text
    health = client.get("/healthz")
    assert health.status_code == 503 and health.json()["data_free_bytes"] < MiB
    (small_disk / "filler").unlink()
    assert client.get("/api/jobs").json() == []
    assert _post(client, job_body(tmp_path)).status_code == 201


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
