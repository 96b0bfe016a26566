"""Hostile requests answered without harm: unbounded frame specs (1), surrogates, NUL bytes and
bad ids (10), values the renderer rejects (12), public binds and Host headers (7), idle
connections and huge bodies (8): failures of issue 13, reproduced and held.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import time
import tracemalloc

import pytest

from service.config import ServiceConfig
from service.db import Job
from service.errors import (
    ConfigError,
    Outcome,
    StorageError,
    as_storage_error,
    outcome_of,
)
from service.http import MONITOR_CSP

from ..conftest import ServiceProcess, job_body, refused_bind, submit, wait_for
from .conftest import MiB, post_json

pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]


# === 1. one request took the API down =================================================
@pytest.mark.parametrize("spec", ["inf", "-inf", "inf:inf", "1:100000000",
                                  "1:50000,1:50001", "0:1x0.0000001"])
def test_1_unbounded_frame_specs_answer_422_in_constant_memory(api, tmp_path, spec):
    client = api()
    assert post_json(client, job_body(tmp_path, frames="1:2")).status_code == 201  # warm imports
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        r = post_json(client, job_body(tmp_path, frames=spec, output_pattern=str(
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


# === 10. answers of 500 ===============================================================
@pytest.mark.parametrize("field", ["usd_path", "output_pattern", "name", "camera", "frames"])
@pytest.mark.parametrize("bad", ["\ud800", "a\x00b"])
def test_10_surrogates_and_nul_bytes_answer_422_naming_the_field(api, tmp_path, field, bad):
    client = api()
    value = {"usd_path": str(tmp_path / "shot.usda") + bad,
             "output_pattern": str(tmp_path / "renders/f.####.exr") + bad,
             "frames": "1:2" + bad}.get(field, "x" + bad)
    r = post_json(client, job_body(tmp_path, **{field: value}))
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
    job_id = post_json(client, job_body(tmp_path)).json()["id"]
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
    from service.leases import Leases
    from service.queue import JobHint
    assert Leases(client.db, client.queue, "w", 30, 3).claim(JobHint(job_id, 1)) is not None
    with client.db.session() as s:  # a done frame whose file is now a link out of the root
        s.execute(update(Frame).where(Frame.job_id == job_id, Frame.index == 0)
                  .values(state="done", path="/etc/passwd"))
    r = client.get(f"/api/jobs/{job_id}/frames/0/thumbnail")
    assert r.status_code == 404 and "moved out of the output roots" in r.json()["detail"]


def test_10_a_surrogate_stored_by_an_earlier_version_never_breaks_a_page(api, tmp_path):
    client = api()
    job_id = post_json(client, job_body(tmp_path)).json()["id"]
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
    assert post_json(client, job_body(tmp_path, name="a\x00b")).status_code == 422
    assert post_json(client, job_body(tmp_path, output_pattern=str(tmp_path / "renders/\ud800.####.exr"))
                 ).status_code == 422
    job_id = post_json(client, job_body(tmp_path)).json()["id"]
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
    r = post_json(client, job_body(tmp_path, **changes))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert field in detail and needle in detail, detail
    assert len(detail) < 400  # a 1 MB camera name is not echoed
    assert client.get("/api/jobs").json() == []


def test_12_disk_full_and_permission_errors_have_one_outcome():
    # a real ENOSPC from the kernel
    with open("/dev/full", "wb", buffering=0) as full, pytest.raises(OSError) as enospc:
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
    assert client.get("/docs").headers["content-security-policy"] == MONITOR_CSP  # no CDN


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
