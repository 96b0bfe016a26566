"""Client of the hdJade render service for DCC tools and scripts: standard library only.

Copy this one file into a Maya/Houdini/Nuke tool if hdjade is not installed there::

    from client import Client
    c = Client("http://farm:8642", token="...")
    job_id = c.submit("/shots/a/shot.usda", "/shots/a/out/shot.####.exr", frames="1:48",
                      chunk=4, priority=10, camera="main_cam", width=1920,
                      settings={"pixelSamples": "2"})
    job = c.wait(job_id, timeout=3600, on_progress=lambda j: print(j["progress"]))
    c.cancel(job_id)

Every method raises :class:`ServiceClientError` (with the server's one-line message and
the HTTP status) on failure.
"""

from __future__ import annotations

import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request
import uuid

DEFAULT_URL = "http://127.0.0.1:8642"
FINAL_STATES = ("done", "failed", "canceled")
SUBMIT_TRIES = 6        # a submission lost in transit is sent again with the same key
SUBMIT_BACKOFF_S = 0.5  # then 1, 1.5, … s between tries


class ServiceClientError(Exception):
    def __init__(self, message: str, status: int | None = None):
        super().__init__(message)
        self.status = status


class Client:
    def __init__(self, url: str | None = None, token: str | None = None,
                 timeout_s: float = 30.0):
        self.url = (url or os.environ.get("HDJADE_SERVER") or DEFAULT_URL).rstrip("/")
        self.token = token if token is not None else os.environ.get("HDJADE_TOKEN")
        self.timeout_s = timeout_s

    # --- jobs ------------------------------------------------------------------
    def submit(self, usd_path: str, output_pattern: str, frames: str | None = None, *,
               chunk: int | None = None, priority: int = 0, name: str | None = None,
               **options) -> str:
        """Submit a job; ``options`` are ``hdjade record`` options by their field names
        (camera, width, height, purposes, complexity, aovs, settings={...}, ...).
        Returns the job id."""
        body = {"usd_path": usd_path, "output_pattern": output_pattern, "priority": priority}
        if frames is not None:
            body["frames"] = frames
        if chunk is not None:
            body["chunk"] = chunk
        if name is not None:
            body["name"] = name
        body.update(options)
        return self._submit(body)

    def submit_options(self, options: dict, *, chunk: int | None = None, priority: int = 0,
                       name: str | None = None) -> str:
        """Submit a full RecordOptions-shaped dict (what ``hdjade submit`` sends)."""
        body = dict(options, priority=priority)
        if chunk is not None:
            body["chunk"] = chunk
        if name is not None:
            body["name"] = name
        return self._submit(body)

    def _submit(self, body: dict) -> str:
        """POST with an Idempotency-Key: when the answer is lost (timeout, connection
        error) or the server could not tell whether the job was stored (503), the same
        body goes again with the same key, and the server answers with the job the first
        attempt created (201, the same body) instead of making a second one."""
        headers = {"Idempotency-Key": uuid.uuid4().hex}
        for attempt in range(SUBMIT_TRIES):
            try:
                return self.request("POST", "/api/jobs", body, headers)["id"]
            except ServiceClientError as e:
                if e.status not in (None, 503) or attempt == SUBMIT_TRIES - 1:
                    raise
            time.sleep(SUBMIT_BACKOFF_S * (attempt + 1))

    def job(self, job_id: str, frames: bool = True, offset: int = 0,
            limit: int | None = None) -> dict:
        """The job with one page of its frames (the server's default page size unless
        ``limit``); ``frames=False`` omits them."""
        q = "?frames=false" if not frames else _page(offset, limit)
        return self.request("GET", f"/api/jobs/{_q(job_id)}{q}")

    def jobs(self, state: str | None = None) -> list[dict]:
        q = f"?state={_q(state)}" if state else ""
        return self.request("GET", f"/api/jobs{q}")

    def frames(self, job_id: str, offset: int = 0, limit: int | None = None) -> list[dict]:
        return self.request("GET", f"/api/jobs/{_q(job_id)}/frames{_page(offset, limit)}")

    def log(self, job_id: str, tail: int = 100) -> list[dict]:
        return self.request("GET", f"/api/jobs/{_q(job_id)}/log?tail={int(tail)}")

    def workers(self) -> list[dict]:
        return self.request("GET", "/api/workers")

    def cancel(self, job_id: str) -> str:
        return self._control(job_id, "cancel")

    def pause(self, job_id: str) -> str:
        return self._control(job_id, "pause")

    def resume(self, job_id: str) -> str:
        return self._control(job_id, "resume")

    def retry(self, job_id: str) -> str:
        return self._control(job_id, "retry")

    def set_priority(self, job_id: str, priority: int) -> dict:
        return self.request("PUT", f"/api/jobs/{_q(job_id)}/priority", {"priority": priority})

    def wait(self, job_id: str, timeout: float | None = None, poll_s: float = 1.0,
             on_progress=None) -> dict:
        """Poll until the job is done, failed or canceled; returns the job (without frames).
        Raises ServiceClientError on timeout."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            job = self.job(job_id, frames=False)
            if on_progress is not None:
                on_progress(job)
            if job["state"] in FINAL_STATES:
                return job
            if deadline is not None and time.monotonic() > deadline:
                raise ServiceClientError(f"job {job_id} still {job['state']} after {timeout} s")
            time.sleep(poll_s)

    def healthy(self) -> bool:
        try:
            return bool(self.request("GET", "/healthz").get("ok"))
        except ServiceClientError:
            return False

    # --- transport -------------------------------------------------------------
    def request(self, method: str, path: str, body: dict | None = None,
                headers: dict | None = None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method,
                                     headers=headers or {})
        req.add_header("Accept", "application/json")
        if data is not None:
            req.add_header("Content-Type", "application/json")
        if self.token:
            req.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                payload = resp.read()
        except urllib.error.HTTPError as e:
            raise ServiceClientError(_detail(e), e.code) from None
        except (urllib.error.URLError, OSError) as e:
            reason = getattr(e, "reason", e)
            raise ServiceClientError(f"{self.url}: cannot reach the service ({reason})") from None
        return json.loads(payload) if payload else None

    def _control(self, job_id: str, verb: str) -> str:
        return self.request("POST", f"/api/jobs/{_q(job_id)}/{verb}")["state"]


def _page(offset: int, limit: int | None) -> str:
    q = [f"offset={int(offset)}"] if offset else []
    q += [f"limit={int(limit)}"] if limit is not None else []
    return "?" + "&".join(q) if q else ""


def _q(text: str) -> str:
    return urllib.parse.quote(str(text), safe="")


def _detail(e) -> str:
    try:
        detail = json.loads(e.read() or b"{}").get("detail")
    except (ValueError, AttributeError):
        detail = None
    if isinstance(detail, list):  # FastAPI validation errors: [{loc, msg}, ...]
        detail = "; ".join(f"{'.'.join(str(x) for x in d.get('loc', [])[1:])}: {d.get('msg')}"
                           for d in detail)
    return f"HTTP {e.code}: {detail or e.reason}"
