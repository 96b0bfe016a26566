"""The HTTP API in-process (FastAPI TestClient, real SQLite state and queue, no workers):
token, path confinement, validation messages, OpenAPI, control transitions."""

from __future__ import annotations

import pytest

from service.config import ServiceConfig
from service.errors import ConfigError

from .conftest import job_body, refused_bind

TOKEN = "s3cret-token"


def test_public_bind_needs_a_token_and_every_api_route_checks_it(api, tmp_path):
    with pytest.raises(ConfigError, match="needs a token"):
        ServiceConfig(host="0.0.0.0").validate()
    client = api(host="0.0.0.0", token=TOKEN)
    assert client.get("/healthz").status_code == 200
    assert client.get("/api/jobs").status_code == 401
    assert client.get("/api/jobs", headers={"Authorization": "Bearer nope"}).status_code == 401
    good = {"Authorization": f"Bearer {TOKEN}"}
    assert client.get("/api/jobs", headers=good).json() == []
    assert client.get(f"/api/workers?token={TOKEN}").status_code == 401  # header or cookie
    created = client.post("/api/jobs", json=job_body(tmp_path), headers=good)
    assert created.status_code == 201 and created.json()["frames_total"] == 4


def test_cli_refuses_a_public_bind_without_a_token(tmp_path):
    assert refused_bind(tmp_path, "0.0.0.0").endswith(
        "binding to 0.0.0.0 needs a token (--token or HDJADE_TOKEN)")


@pytest.mark.parametrize("changes, status, needle", [
    ({"usd_path": "/etc/hosts"}, 403, "'/etc/hosts' is outside the allowed roots"),
    ({"usd_path": "../../../etc/hosts"}, 403, "'../../../etc/hosts' is outside"),
    ({"usd_path": "missing.usda"}, 422, "'missing.usda': no such file"),
    ({"output_pattern": "/var/tmp/f.####.exr"}, 403, "'/var/tmp/f.####.exr' is outside"),
    ({"output_pattern": "renders/../../f.####.exr"}, 403, "renders/../../f.####.exr"),
    ({"frames": "1:x"}, 422, "invalid frame spec '1:x'"),
    ({"output_pattern": "renders/f.exr"}, 422, "exactly one frame placeholder"),
    ({"settings": {"cubeFaceSize": "huge"}}, 422, "cubeFaceSize: bad value 'huge'"),
    ({"priority": 5000}, 422, "priority: Input should be less than or equal to 1000"),
    ({"session_layer": "/etc/passwd"}, 403, "'/etc/passwd' is outside"),
])
def test_bad_submissions_name_the_problem(api, tmp_path, changes, status, needle):
    client = api()
    r = client.post("/api/jobs", json=job_body(tmp_path, **changes))
    assert r.status_code == status, r.text
    assert needle in r.json()["detail"]
    assert client.get("/api/jobs").json() == []  # nothing was created


def test_job_views_controls_and_openapi(api, tmp_path):
    client = api()
    job_id = client.post("/api/jobs", json=job_body(tmp_path, name="hero")).json()["id"]
    job = client.get(f"/api/jobs/{job_id}").json()
    assert job["name"] == "hero" and job["state"] == "queued" and job["chunks"] == {"queued": 2}
    assert [f["path"].rsplit("/", 1)[1] for f in job["frames"]] == [
        "f.0001.exr", "f.0002.exr", "f.0003.exr", "f.0004.exr"]
    assert job["options"]["width"] == 32 and job["options"]["purposes"] == ["default", "proxy"]
    assert client.post(f"/api/jobs/{job_id}/pause").json()["state"] == "paused"
    assert client.post(f"/api/jobs/{job_id}/pause").status_code == 409
    assert client.post(f"/api/jobs/{job_id}/resume").json()["state"] == "queued"
    assert client.put(f"/api/jobs/{job_id}/priority", json={"priority": 7}).json()["priority"] == 7
    assert client.post(f"/api/jobs/{job_id}/cancel").json()["state"] == "canceled"
    assert {f["state"] for f in client.get(f"/api/jobs/{job_id}/frames").json()} == {"canceled"}
    assert client.post(f"/api/jobs/{job_id}/retry").json()["state"] == "queued"
    kinds = [e["kind"] for e in client.get(f"/api/jobs/{job_id}/log").json()]
    assert kinds == ["submitted", "paused", "resumed", "priority", "canceled", "retried"]
    assert client.get("/api/jobs/nope").status_code == 404
    assert client.get(f"/api/jobs/{job_id}/frames/0/thumbnail").status_code == 404
    paths = client.get("/openapi.json").json()["paths"]
    for path in ("/api/jobs", "/api/jobs/{job_id}", "/api/jobs/{job_id}/frames",
                 "/api/jobs/{job_id}/pause", "/api/jobs/{job_id}/resume",
                 "/api/jobs/{job_id}/cancel", "/api/jobs/{job_id}/retry",
                 "/api/jobs/{job_id}/priority", "/api/jobs/{job_id}/log", "/api/events",
                 "/api/workers", "/healthz"):
        assert path in paths, path
    page = client.get("/")
    assert page.status_code == 200 and "monitor.js" in page.text
