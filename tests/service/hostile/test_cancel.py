"""Cancel and timeouts that hold: special files are refused before they are opened, a stage
stuck opening is killed by cancel or by the prepare timeout, and the next job runs at once
— on both backends."""

from __future__ import annotations

import os
import re
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest

from service import views
from service.client import ServiceClientError
from service.config import ServiceConfig
from service.db import Database
from service.errors import JobSpecError
from service.jobs import Jobs
from service.queue import ChunkQueue
from service.worker import Worker

from ..conftest import FAST_OPTIONS, submit, wait_for
from .test_confinement import IMAGE_LOOK, LOOK_USDA
from .wedge import WEDGE_SUFFIX, WEDGED

pytestmark = [pytest.mark.service, pytest.mark.timeout(300)]
FIFO = "is a FIFO (named pipe), not a regular file"


# === special files: stat, never open ==================================================
def _special_scene(folder: Path, kind: str, shot: Path) -> tuple[Path, Path]:
    """(scene, the special file it names) for ``kind``; every file lies inside ``folder``."""
    from pxr import Sdf
    folder.mkdir(exist_ok=True)
    special = folder / {"texture": "pipe.png", "mtlx document": "pipe.mtlx",
                        "mtlx texture": "pipe.png", "socket": "sock.usda"}.get(kind, "pipe.usda")
    if kind == "socket":
        server = socket.socket(socket.AF_UNIX)
        server.bind(str(special))  # a socket file; kept open by the test's process
        _SOCKETS.append(server)
    else:
        os.mkfifo(special)
    scene = folder / "scene.usda"
    if kind.startswith("mtlx"):
        doc = special.name if kind == "mtlx document" else "look.mtlx"
        if kind == "mtlx texture":
            (folder / doc).write_text(IMAGE_LOOK.format(prefix="", include="", file=special.name))
        scene.write_text(LOOK_USDA.format(shot=shot, doc=doc))
        return scene, special
    layer = Sdf.Layer.CreateNew(str(scene))
    layer.subLayerPaths.append(str(shot))
    if kind in ("sublayer", "socket"):
        layer.subLayerPaths.append(special.name)
    prim = Sdf.CreatePrimInLayer(layer, "/World/dep")
    prim.specifier = Sdf.SpecifierOver if kind == "texture" else Sdf.SpecifierDef
    if kind == "reference":
        prim.referenceList.Prepend(Sdf.Reference(special.name, "/Extra"))
    elif kind == "payload":
        prim.payloadList.Prepend(Sdf.Payload(special.name, "/Extra"))
    elif kind == "texture":
        prim.typeName = "Shader"
        Sdf.AttributeSpec(prim, "inputs:file", Sdf.ValueTypeNames.Asset).default = \
            Sdf.AssetPath(special.name)
    layer.Save()
    return scene, special


_SOCKETS: list[socket.socket] = []
KINDS = ["sublayer", "reference", "payload", "texture", "mtlx document", "mtlx texture",
         "socket"]


@pytest.mark.parametrize("kind", KINDS)
def test_special_files_are_refused_before_they_are_opened(farm, kind):
    """Before: a FIFO sublayer blocked the render server in open(); cancel freed nothing."""
    scene, special = _special_scene(farm.inside / kind.replace(" ", "-"), kind, farm.shot)
    t0 = time.monotonic()
    job = farm.job(farm.submit(scene, f"special-{kind.replace(' ', '-')}/f.####.exr", "1"))
    took = time.monotonic() - t0
    what = "a socket" if kind == "socket" else "a FIFO (named pipe)"
    assert job["state"] == "failed", job
    assert f"'{special}'" in job["error"] and f"is {what}, not a regular file" in job["error"]
    assert farm.events(job["id"], "retry") == []
    assert took < 30.0, f"{took:.1f} s"          # refused, not timed out
    assert farm.job(farm.submit(farm.shot, f"after-{kind.replace(' ', '-')}/f.####.exr",
                                "1"))["state"] == "done"
    for s in _SOCKETS:
        s.close()
    _SOCKETS.clear()


def test_a_special_file_as_the_stage_answers_422_at_submit(farm):
    os.mkfifo(farm.inside / "stage.usda")
    with pytest.raises(JobSpecError, match=re.escape(f"stage.usda' {FIFO}")):
        farm.submit(farm.inside / "stage.usda", "fifo-stage/f.####.exr", "1")


# === a stage stuck opening: cancel, and the prepare timeout ===========================
@pytest.fixture(params=["sqlite", "redis+postgresql"])
def engines(request, tmp_path) -> dict:
    if request.param == "sqlite":
        return {"queue_url": f"sqlite:///{tmp_path / 'queue.db'}"}
    url, name = request.getfixturevalue("redis_queue")
    return {"queue_url": url, "queue_name": name,
            "db_url": request.getfixturevalue("pg_database")}


class ThreadedWorker:
    """A real worker loop (its render server a subprocess with the wedged Recorder) in a
    thread, and the API side's Jobs on their own connections."""

    def __init__(self, tmp_path: Path, shot_dir: Path, engines: dict, **config):
        self.config = ServiceConfig(data_dir=str(tmp_path / "data"), **engines,
                                    input_roots=(str(shot_dir), str(tmp_path)),
                                    output_roots=(str(tmp_path),), lease_s=30, heartbeat_s=1,
                                    poll_s=0.05, **config).validate()
        self.worker = Worker(self.config, factory=WEDGED, worker_id="wedged")
        self.db = Database(self.config.resolved_db_url).create_all()
        self.queue = ChunkQueue(self.config.resolved_queue_url, self.config.queue_name)
        self.jobs = Jobs(self.config, self.db, self.queue)
        self.thread = threading.Thread(target=self.worker.run, daemon=True)
        self.thread.start()
        wait_for(lambda: self.worker.server.pid, 60, "the render server")

    def submit(self, usd: Path, out: Path, frames: str = "1") -> str:
        body = {"usd_path": str(usd), "output_pattern": str(out), "frames": frames,
                **FAST_OPTIONS}
        body["settings"] = sorted(body["settings"].items())
        return self.jobs.submit(self.jobs.validate(body, chunk=1))

    def state(self, job_id: str) -> dict:
        return views.get_job(self.db, job_id, with_frames=False)

    def close(self):
        self.worker.request_stop()
        self.thread.join(30)
        self.queue.close()
        self.db.dispose()


def _wedged_stage(tmp_path: Path, shot: Path) -> Path:
    stage = tmp_path / f"stuck{WEDGE_SUFFIX}"
    shutil.copy(shot, stage)
    os.mkfifo(tmp_path / "stuck.fifo")       # not named by the stage: no check can see it
    return stage


def test_cancel_frees_a_worker_stuck_opening_a_stage(tmp_path, shot_dir, engines):
    farm = ThreadedWorker(tmp_path, shot_dir, engines)  # prepare timeout: 120 s
    try:
        stuck = farm.submit(_wedged_stage(tmp_path, shot_dir / "shot.usda"),
                            tmp_path / "stuck/f.####.exr")
        wait_for(lambda: farm.state(stuck)["state"] == "running", 30, "the chunk claimed")
        pid = farm.worker.server.pid
        time.sleep(1.0)                              # the render server blocks in open()
        assert farm.worker._lease is not None and farm.state(stuck)["frames_done"] == 0
        canceled_at = time.monotonic()
        assert farm.jobs.cancel(stuck) == "canceled"
        wait_for(lambda: farm.worker._lease is None, 10, "the worker free")
        freed_in = time.monotonic() - canceled_at
        after = farm.submit(shot_dir / "shot.usda", tmp_path / "after/f.####.exr")
        wait_for(lambda: farm.state(after)["state"] == "done", 60, "the next job done")
        next_done_in = time.monotonic() - canceled_at
        print(f"stuck in open(): worker free {freed_in:.2f} s after cancel, next job done "
              f"{next_done_in:.2f} s after cancel (prepare timeout 120 s)")
        assert freed_in < 5.0 and next_done_in < 60.0
        assert farm.worker.server.pid not in (None, pid)    # killed, a fresh one started
    finally:
        farm.close()


def test_a_stage_stuck_opening_is_killed_by_the_prepare_timeout(tmp_path, shot_dir, engines):
    farm = ThreadedWorker(tmp_path, shot_dir, engines, prepare_timeout_s=3.0, max_attempts=1)
    try:
        t0 = time.monotonic()
        stuck = farm.submit(_wedged_stage(tmp_path, shot_dir / "shot.usda"),
                            tmp_path / "stuck/f.####.exr")
        after = farm.submit(shot_dir / "shot.usda", tmp_path / "after/f.####.exr")
        wait_for(lambda: farm.state(after)["state"] == "done", 60, "the next job done")
        took = time.monotonic() - t0
        job = farm.state(stuck)
        print(f"stuck in open(): failed by the 3 s prepare timeout; next job done {took:.2f} s "
              "after both were submitted (frame timeout 1800 s)")
        assert job["state"] == "failed"
        assert "timed out after 3 s opening the stage" in job["error"], job["error"]
        assert took < 60.0
    finally:
        farm.close()


# === the bar: a FIFO sublayer job, canceled; the next job done within 60 s ============
def test_after_a_fifo_sublayer_job_is_canceled_the_next_job_is_done_in_60_s(one_worker,
                                                                            shot_dir):
    c = one_worker.client
    folder = shot_dir / f"fifo-{one_worker.port}"
    scene, _special = _special_scene(folder, "sublayer", shot_dir / "shot.usda")
    t0 = time.monotonic()
    stuck = c.submit(str(scene), str(folder / "out/f.####.exr"), "1:8", chunk=8, **FAST_OPTIONS)
    wait_for(lambda: c.job(stuck, frames=False)["state"] != "queued", 30, "the job taken")
    if c.job(stuck, frames=False)["state"] in ("queued", "running"):
        try:
            c.cancel(stuck)
        except ServiceClientError as e:      # it failed (the FIFO refused) in between
            if e.status != 409 or c.job(stuck, frames=False)["state"] != "failed":
                raise
    canceled = time.monotonic()
    after = submit(c, shot_dir, "shot.usda", f"fifo-after-{one_worker.port}/f.####.exr", "1")
    assert c.wait(after, timeout=60, poll_s=0.05)["state"] == "done", one_worker.log()
    recovered = time.monotonic() - canceled
    job = c.job(stuck, frames=False)
    print(f"FIFO sublayer: job {job['state']} {canceled - t0:.2f} s after submit; the next "
          f"job done {recovered:.2f} s after the cancel")
    assert job["state"] in ("failed", "canceled") and recovered < 60.0
    if job["state"] == "failed":
        assert FIFO in job["error"]
