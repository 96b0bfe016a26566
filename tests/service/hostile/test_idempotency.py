"""Idempotency by the book: every retry with the same Idempotency-Key and body gets the first
answer (201, the same body) — 20 at once included — the same key with another body is a
422 that says so, and ``hdjade submit`` whose answer is lost finds the job it created
instead of reporting a failure — on both backends."""

from __future__ import annotations

import json
import socket
import threading
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor

import pytest

from delegate.cli.main import main

from ..conftest import FAST_OPTIONS, ServiceProcess, free_port

pytestmark = [pytest.mark.service, pytest.mark.timeout(240)]
KEY = "retry-key-0001"


@pytest.fixture(params=["sqlite", "postgresql"])
def api_server(request, shot_dir, tmp_path):
    """``serve --workers 0`` (nothing renders: the jobs stay queued) on each backend."""
    extra = [] if request.param == "sqlite" else ["--db", request.getfixturevalue("pg_database")]
    svc = ServiceProcess(shot_dir, workers=0, data_dir=tmp_path / "data", extra=extra)
    yield svc
    svc.stop()


def _post(url: str, body: dict, key: str) -> tuple[int, dict]:
    req = urllib.request.Request(url + "/api/jobs", data=json.dumps(body).encode(),
                                 method="POST", headers={"Content-Type": "application/json",
                                                         "Idempotency-Key": key})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def _body(shot_dir, folder: str, frames: str = "1:8") -> dict:
    return {"usd_path": str(shot_dir / "shot.usda"), "frames": frames, "chunk": 2,
            "output_pattern": str(shot_dir / folder / "f.######.exr"), **FAST_OPTIONS}


def test_20_concurrent_posts_with_one_key_make_one_job_and_get_one_answer(api_server,
                                                                          shot_dir):
    body = _body(shot_dir, f"idem-{api_server.port}", frames="1:20000")
    with ThreadPoolExecutor(20) as pool:
        answers = list(pool.map(lambda _: _post(api_server.url, body, KEY), range(20)))
    statuses = sorted(status for status, _ in answers)
    assert statuses == [201] * 20, [a for a in answers if a[0] != 201][:3]
    assert len({json.dumps(answer, sort_keys=True) for _, answer in answers}) == 1
    assert answers[0][1]["state"] == "queued" and answers[0][1]["frames_total"] == 20000
    assert len(api_server.client.jobs()) == 1
    # Later retries get the very same answer; another body under the key is refused.
    assert _post(api_server.url, body, KEY) == answers[0]
    status, answer = _post(api_server.url, dict(body, frames="1:10"), KEY)
    assert status == 422 and "with a different body" in answer["detail"]
    assert answers[0][1]["id"] in answer["detail"]
    assert len(api_server.client.jobs()) == 1


class LossyProxy:
    """A TCP proxy in front of the service that forwards the first ``POST /api/jobs`` and
    hangs up on the client before the answer (a lost answer: a timeout, a reset); every
    other request passes through. It records each request's Idempotency-Key."""

    def __init__(self, target_port: int):
        self.target, self.keys, self.dropped = target_port, [], 0
        self.listener = socket.create_server(("127.0.0.1", free_port()))
        self.url = f"http://127.0.0.1:{self.listener.getsockname()[1]}"
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            threading.Thread(target=self._relay, args=(client,), daemon=True).start()

    def _relay(self, client: socket.socket):
        with client, socket.create_connection(("127.0.0.1", self.target)) as server:
            request = _read_request(client)
            head = request.split(b"\r\n\r\n", 1)[0].decode("latin-1").lower()
            if head.startswith("post /api/jobs "):
                self.keys.append(next(line.split(":", 1)[1].strip() for line in
                                      head.split("\r\n") if line.startswith("idempotency-key")))
            server.sendall(request)
            if head.startswith("post /api/jobs ") and not self.dropped:
                self.dropped = 1
                client.shutdown(socket.SHUT_RDWR)    # the answer is lost on the way back
                while server.recv(65536):            # the service still does its work
                    pass
                return
            while chunk := server.recv(65536):
                client.sendall(chunk)

    def close(self):
        self.listener.close()


def _read_request(sock: socket.socket) -> bytes:
    data = b""
    while b"\r\n\r\n" not in data:
        data += sock.recv(65536)
    head, _, body = data.partition(b"\r\n\r\n")
    length = next((int(line.split(b":", 1)[1]) for line in head.split(b"\r\n")
                   if line.lower().startswith(b"content-length:")), 0)
    while len(body) < length:
        body += sock.recv(65536)
    return head + b"\r\n\r\n" + body


def test_hdjade_submit_whose_answer_is_lost_finds_its_job(api_server, shot_dir, capsys):
    proxy = LossyProxy(api_server.port)
    try:
        code = main(["submit", "--server", proxy.url, str(shot_dir / "shot.usda"),
                     "--frames", "1:100000", "--chunk", "1",
                     "-o", str(shot_dir / f"lost-{api_server.port}/f.######.exr"),
                     "-w", "32", "--imageHeight", "32"])
        out, err = capsys.readouterr()
    finally:
        proxy.close()
    assert code == 0, err
    assert proxy.dropped == 1 and len(proxy.keys) >= 2
    assert len(set(proxy.keys)) == 1 and len(proxy.keys[0]) >= 16   # one key, every try
    jobs = api_server.client.jobs()
    assert [j["id"] for j in jobs] == [out.strip().splitlines()[-1]]
    assert jobs[0]["frames_total"] == 100_000
