"""`hdjade submit | jobs | job | cancel | pause | resume | retry` against the embedded service,
through the real CLI entry point (delegate.cli.main.main)."""

from __future__ import annotations

import json

import pytest

from delegate.cli.main import main

pytestmark = [pytest.mark.service, pytest.mark.slow, pytest.mark.timeout(120)]
FAST = ["-w", "32", "--imageHeight", "32", "--set", "pixelSamples=1",
        "--set", "shadowMapSize=128", "--set", "cubeFaceSize=8"]


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_submit_prints_the_id_last_and_job_shows_frame_states(embedded, shot_dir, capsys):
    server = ["--server", embedded.url]
    code, out, _ = _run(capsys, "submit", *server, str(shot_dir / "shot.usda"), "--frames",
                        "1:4", "--output", str(shot_dir / "cli/f.####.exr"), "--chunk", "2",
                        "--priority", "3", "--name", "cli shot", *FAST)
    assert code == 0
    job_id = out.strip().splitlines()[-1]
    assert len(job_id) == 12 and "4 frames" in out
    embedded.client.wait(job_id, timeout=60, poll_s=0.1)

    code, out, _ = _run(capsys, "job", *server, job_id, "--json")
    job = json.loads(out)
    assert code == 0 and job["state"] == "done" and job["priority"] == 3
    assert [f["state"] for f in job["frames"]] == ["done"] * 4
    assert job["options"]["settings"] == [["cubeFaceSize", "8"], ["pixelSamples", "1"],
                                          ["shadowMapSize", "128"]]
    code, out, _ = _run(capsys, "job", *server, job_id)
    assert "state: done" in out and out.count(" done ") >= 4 and "f.0004.exr" in out
    code, out, _ = _run(capsys, "jobs", *server)
    assert code == 0 and job_id in out and "cli shot" in out
    code, out, err = _run(capsys, "retry", *server, job_id)
    assert code == 1 and err.strip() == f"hdjade: HTTP 409: cannot retry job {job_id}: it is done"


def test_submit_json_wait_and_controls(embedded, shot_dir, capsys):
    server = ["--server", embedded.url]
    code, out, _ = _run(capsys, "submit", *server, str(shot_dir / "shot.usda"), "-f", "1:2",
                        "-o", str(shot_dir / "cli2/f.####.exr"), "--json", "--wait", *FAST)
    assert code == 0 and json.loads(out)["state"] == "done"
    long_job = embedded.client.submit(str(shot_dir / "long.usda"),
                                      str(shot_dir / "cli3/f.####.exr"), "1:48", chunk=4,
                                      width=64, height=64)
    assert _run(capsys, "pause", *server, long_job)[1].strip() == f"job {long_job}: paused"
    assert _run(capsys, "resume", *server, long_job)[0] == 0
    assert _run(capsys, "cancel", *server, long_job)[1].strip() == f"job {long_job}: canceled"
    assert _run(capsys, "retry", *server, long_job)[0] == 0
    assert embedded.client.wait(long_job, timeout=90, poll_s=0.1)["state"] == "done"


def test_user_errors_are_one_line(embedded, shot_dir, capsys):
    server = ["--server", embedded.url]
    code, _, err = _run(capsys, "submit", *server, str(shot_dir / "shot.usda"), "-f", "1:x",
                        "-o", str(shot_dir / "bad/f.####.exr"))
    assert code == 1 and err.count("\n") == 1 and "invalid frame spec '1:x'" in err
    code, _, err = _run(capsys, "job", *server, "nope")
    assert code == 1 and err.strip() == "hdjade: HTTP 404: no job 'nope'"
    code, _, err = _run(capsys, "jobs", "--server", "http://127.0.0.1:9")
    assert code == 1 and "cannot reach the service" in err and err.count("\n") == 1
