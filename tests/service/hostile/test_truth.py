"""Say one thing, and the truth: the record options and the limits are defined once (help,
validator, schema and docs agree), cancel is described once, a long frame reports its
tiles, the token leaves no trace, /docs works offline, skipped shared-asset tests say so
in one line — and service/ never imports delegate.cli."""

from __future__ import annotations

import ast
import fcntl
import json
import os
import pty
import struct
import subprocess
import sys
import termios
import urllib.request

import pytest
from sqlalchemy import select

from delegate.cli.main import build_parser
from delegate.limits import MAX_FRAMES, MAX_IMAGE_SIDE, image_side_range, limits_table
from service.db import Frame
from service.verbs import CONTROL_VERBS

from ..conftest import REPO, ServiceProcess, job_body, service_env
from .conftest import post_json

pytestmark = [pytest.mark.timeout(240)]
README = (REPO / "README.md").read_text()
SERVICE_DOC = REPO / "docs" / "service.md"


def _service_section() -> str:
    start = README.index("## Batch render service")
    end = README.index("\n## ", start + 3)
    return README[start:end]


def _subparser(name: str):
    parser = build_parser([name])
    return parser._subparsers._group_actions[0].choices[name]


def _options(parser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


# === 7. one definition of the record options; no import of delegate.cli in service ====
def test_record_options_are_defined_once_and_service_never_imports_delegate_cli():
    imported = []
    for path in sorted((REPO / "service").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            imported += [(path.name, n) for n in names if n.startswith("delegate.cli")]
    assert imported == []                      # before: service/cli.py imported two
    record = _options(_subparser("record")) - {"--stats", "--verbose", "-v"}
    submit = _options(_subparser("submit"))
    assert record - submit == set()            # before: -sl and --strict were missing
    assert len(record) == 23                  # 21 record flags and -h, --help


# === 6. one source for limits, stated in help, validator, schema and docs ===========
def test_limits_are_one_number_in_the_help_the_validator_the_schema_and_the_docs(api, tmp_path):
    for command in ("record", "submit"):
        text = " ".join(_subparser(command).format_help().split())
        assert f"image width (960), {image_side_range()}" in text, command
        assert f"at most {MAX_FRAMES:,} frames" in text
    client = api()
    r = post_json(client, job_body(tmp_path, width=MAX_IMAGE_SIDE + 1))
    assert r.status_code == 422 and f"not in [16, {MAX_IMAGE_SIDE}]" in r.json()["detail"]
    schema = client.get("/openapi.json").json()["components"]["schemas"]["JobSubmit"]
    assert image_side_range() in schema["properties"]["width"]["description"]
    assert limits_table() in SERVICE_DOC.read_text()       # the docs carry the same table
    assert "16384 px" not in _service_section()


# === 6. cancel semantics stated once ===================================================
def test_cancel_is_described_once_in_help_api_and_readme(api):
    for verb in ("cancel", "pause"):
        text = CONTROL_VERBS[verb]
        assert " ".join(_subparser(verb).format_help().split()).count(text[1:]) == 1
        assert text in " ".join(_service_section().split()), verb
        op = api().get("/openapi.json").json()["paths"][f"/api/jobs/{{job_id}}/{verb}"]
        assert op["post"]["description"] == text[0].upper() + text[1:] + "."
    assert "the frame in flight finishes" not in CONTROL_VERBS["cancel"]


# === 6. tiles of a long frame ==========================================================
TILED = {"width": 64, "height": 64, "settings": {"pixelSamples": "1", "tileSize": "16"}}


def test_a_frame_drawn_in_tiles_reports_them_to_the_service(farm):
    job = farm.job(farm.submit(farm.shot, "tiled/f.####.exr", "1", **TILED))
    assert job["state"] == "done", job["error"]
    frame = job["frames"][0]
    assert (frame["tiles_done"], frame["tiles_total"]) == (16, 16)
    with farm.worker.db.read() as s:                      # noted while it rendered
        assert s.scalar(select(Frame.progress_at).where(Frame.job_id == job["id"])) is not None


def test_record_shows_the_tiles_of_one_frame_on_a_terminal_and_in_stats(tmp_path):
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "delegate", "record",
                             str(REPO / "scenes/lambert_sphere.usda"), str(tmp_path / "t.exr"),
                             "-w", "64", "--set", "tileSize=16", "--stats",
                             str(tmp_path / "s.json")], stderr=slave, stdout=subprocess.DEVNULL,
                            env=service_env())
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    assert proc.wait(120) == 0
    assert "16/16" in seen.decode() and "tile/s" in seen.decode()
    assert json.loads((tmp_path / "s.json").read_text())["frames"][0]["tiles"] == 16
    from delegate.cli.record import TileProgress
    stats = TileProgress(False, str(tmp_path / "p.json"), [])
    stats(5, 16)                                      # a big frame's stats while it draws
    assert json.loads((tmp_path / "p.json").read_text())["current"] == {
        "tiles_done": 5, "tiles_total": 16}


# === 6. the token: header first, a cookie after the monitor's first load ==============
TOKEN = "t0ken-that-must-not-leak"


def test_the_token_is_taken_once_by_the_monitor_then_a_cookie(api):
    client = api(host="0.0.0.0", token=TOKEN, allowed_hosts=("127.0.0.1",))
    first = client.get(f"/?token={TOKEN}", follow_redirects=False)
    assert first.status_code == 303 and first.headers["location"] == "/"
    cookie = first.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie.replace("Strict", "strict")
    assert client.get("/api/jobs").status_code == 200              # the cookie
    assert client.get(f"/api/jobs?token={TOKEN}").status_code == 401
    assert client.post("/api/jobs/0123456789ab/cancel",
                       headers={"origin": "http://evil.example"}).status_code == 401
    assert client.get("/?token=wrong", follow_redirects=False).status_code == 401
    client.cookies.clear()
    assert client.get("/api/jobs").status_code == 401
    assert client.get("/api/jobs", headers={"Authorization": f"Bearer {TOKEN}"}).status_code \
        == 200


def test_the_token_leaves_no_trace_in_the_service_logs(shot_dir, tmp_path):
    svc = ServiceProcess(shot_dir, workers=0, data_dir=tmp_path / "data", token=TOKEN)
    try:
        opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor())
        with opener.open(f"{svc.url}/?token={TOKEN}", timeout=10) as page:
            assert page.url == f"{svc.url}/" and b"monitor.js" in page.read()
        with opener.open(f"{svc.url}/api/jobs", timeout=10) as jobs:
            assert json.loads(jobs.read()) == []
    finally:
        svc.stop()
    assert TOKEN not in svc.log()


# === 6. /docs without a CDN ============================================================
def test_docs_is_a_local_page_generated_from_the_schema(api):
    client = api()
    page = client.get("/docs")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    text = page.text
    assert "<script" not in text and "cdn" not in text.lower() and "https://" not in text
    for path in client.get("/openapi.json").json()["paths"]:
        assert f"<code>{path}</code>" in text, path
    assert client.get("/monitor/api.css").status_code == 200
    assert client.get("/redoc").status_code == 404
    assert "script-src 'self'" in page.headers["content-security-policy"]


# === 6. skipped shared-asset tests say so in one line ==================================
def test_shared_asset_tests_say_in_one_line_that_they_were_skipped(tmp_path):
    test = tmp_path / "test_needs_shared.py"
    test.write_text("from tests.conftest import shared_asset\n\n"
                    "def test_a():\n    shared_asset('a.usda')\n\n"
                    "def test_b():\n    shared_asset('b.usda')\n")
    env = dict(service_env(), HDJADE_SHARED=str(tmp_path / "nowhere"))
    command = [sys.executable, "-m", "pytest", "-q", "-p", "tests.conftest", str(test),
               "--rootdir", str(tmp_path), "-p", "no:cacheprovider"]
    env.pop("CI", None)
    local = subprocess.run(command, capture_output=True, text=True, env=env, cwd=REPO,
                           timeout=120, check=False)
    lines = [line for line in local.stdout.splitlines() if line.startswith("hdjade: ")]
    assert local.returncode == 0 and lines == [(
        f"hdjade: 2 test(s) skipped: the shared assets are missing ({tmp_path / 'nowhere'}"
        "/assets not found; clone them next to the repository, or set HDJADE_SHARED); "
        "with CI=true they fail instead")], local.stdout
    ci = subprocess.run(command, capture_output=True, text=True, env=dict(env, CI="true"),
                        cwd=REPO, timeout=120, check=False)
    assert ci.returncode == 1 and "2 failed" in ci.stdout
    assert "required in CI: ../shared/assets/a.usda not present" in ci.stdout
