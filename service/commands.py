"""Subcommands of the batch render service: serve, worker, submit, jobs, job, cancel, pause,
resume, retry.

``register(subparsers)`` is called by ``delegate/cli/main.py`` (``hdjade``) and
``service/__main__.py`` (``python -m service``). Only argparse lives here: each command's
body is in ``service/cli.py`` and is imported when the command runs, so ``hdjade record``
works without the service extras (FastAPI, Huey, SQLAlchemy). ``submit`` takes the record
options from their one definition, ``delegate/record_options.py``.
"""

from __future__ import annotations

import argparse
import os

from .verbs import CONTROL_VERBS

DEFAULT_SERVER = "http://127.0.0.1:8642"


def register(subparsers) -> None:
    _serve(subparsers.add_parser(
        "serve", help="run the render service: HTTP API, monitor page and local workers"))
    _worker(subparsers.add_parser(
        "worker", help="run one render worker against a queue and a state database"))
    _submit(subparsers.add_parser(
        "submit", help="submit a shot to the render service; prints the job id last"))
    jobs = subparsers.add_parser("jobs", help="list the service's jobs")
    _client_args(jobs)
    jobs.add_argument("--state", help="only jobs in this state")
    jobs.add_argument("--json", action="store_true", help="print JSON")
    jobs.set_defaults(func=_run("jobs"))
    job = subparsers.add_parser("job", help="show one job with its per-frame states")
    _client_args(job)
    job.add_argument("job_id", metavar="ID")
    job.add_argument("--json", action="store_true", help="print JSON")
    job.add_argument("--log", type=int, default=0, metavar="N", help="also show N log lines")
    job.set_defaults(func=_run("job"))
    for verb, text in CONTROL_VERBS.items():
        p = subparsers.add_parser(verb, help=text, description=text[0].upper() + text[1:] + ".")
        _client_args(p)
        p.add_argument("job_id", metavar="ID")
        p.set_defaults(func=_run("control"), verb=verb)


def _run(name: str):
    def run(args) -> int:
        from service import cli as commands
        return getattr(commands, name)(args)
    return run


def _client_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--server", default=os.environ.get("HDJADE_SERVER", DEFAULT_SERVER),
                   help="service URL (env HDJADE_SERVER; default %(default)s)")
    p.add_argument("--token", default=None, help="API token (env HDJADE_TOKEN)")


def _engine_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("queue and state")
    g.add_argument("--data-dir", default=None,
                   help="embedded queue/state databases (env HDJADE_DATA_DIR; "
                        "default ~/.local/share/hdjade/service)")
    g.add_argument("--queue", dest="queue_url", default=None, metavar="URL",
                   help="sqlite:////path/queue.db (default, in the data dir) or "
                        "redis://host:6379/0 (env HDJADE_QUEUE_URL)")
    g.add_argument("--db", dest="db_url", default=None, metavar="URL",
                   help="sqlite:////path/state.db (default) or "
                        "postgresql+psycopg://user@host/db (env HDJADE_DB_URL)")
    g.add_argument("--queue-name", default=None, help="queue name / Redis key prefix")
    g = p.add_argument_group("leases")
    g.add_argument("--lease", dest="lease_s", type=float, default=None, metavar="S",
                   help="seconds a chunk stays leased without a heartbeat (default 60)")
    g.add_argument("--heartbeat", dest="heartbeat_s", type=float, default=None, metavar="S",
                   help="seconds between lease renewals (default 5)")
    g.add_argument("--reaper", dest="reaper_s", type=float, default=None, metavar="S",
                   help="seconds between expired-lease scans (default 5)")
    g.add_argument("--max-attempts", type=int, default=None,
                   help="tries per chunk before its job fails (default 3)")
    g.add_argument("--frame-timeout", dest="frame_timeout_s", type=float, default=None,
                   metavar="S", help="kill the render server after S seconds on one frame "
                                     "(default 1800)")
    g.add_argument("--prepare-timeout", dest="prepare_timeout_s", type=float, default=None,
                   metavar="S", help="kill the render server after S seconds opening a "
                                     "job's stage (default 120)")
    g.add_argument("--poll", dest="poll_s", type=float, default=None, metavar="S",
                   help=argparse.SUPPRESS)


def _serve(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=None, help="bind address (default 127.0.0.1; any other "
                                                "address needs --token)")
    p.add_argument("--port", type=int, default=None, help="HTTP port (default 8642)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes "
                                                            "(default 1; 0 = API only)")
    p.add_argument("--token", default=None, help="API token (env HDJADE_TOKEN)")
    p.add_argument("--root", action="append", default=[], metavar="DIR",
                   help="allow inputs and outputs under DIR (repeatable; default: the "
                        "current directory)")
    p.add_argument("--input-root", action="append", default=[], metavar="DIR",
                   help="allow USD inputs under DIR (repeatable)")
    p.add_argument("--output-root", action="append", default=[], metavar="DIR",
                   help="allow outputs under DIR (repeatable)")
    p.add_argument("--chunk", dest="default_chunk", type=int, default=None,
                   help="frames per chunk when a job gives none (default 4)")
    g = p.add_argument_group("HTTP limits")
    g.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="answer requests for this Host name too (repeatable; default: the "
                        "loopback names on a loopback bind, any name on a public one)")
    g.add_argument("--max-body", dest="max_body_bytes", type=int, default=None, metavar="BYTES",
                   help="largest request body (default 1 MiB)")
    g.add_argument("--http-timeout", dest="http_header_timeout_s", type=float, default=None,
                   metavar="S", help="seconds a connection may take to send a request's "
                                     "headers (default 10)")
    g.add_argument("--max-connections", dest="http_max_connections", type=int, default=None,
                   help="open connections beyond this are closed at once (default 512)")
    g.add_argument("--min-free-mb", type=float, default=None, metavar="MB",
                   help="/healthz reports degraded below this free space (default 512)")
    g.add_argument("--stall", dest="stall_s", type=float, default=None, metavar="S",
                   help="/healthz reports stalled when work waits and nothing progressed "
                        "for S seconds (default 900)")
    _engine_args(p)
    p.set_defaults(func=_run("serve"))


def _worker(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", dest="worker_id", default=None,
                   help="worker name (default host-pid-random)")
    _engine_args(p)
    p.set_defaults(func=_run("worker"))


def _submit(p: argparse.ArgumentParser) -> None:
    from delegate.record_options import add_record_options
    _client_args(p)
    p.add_argument("usd_path", metavar="FILE", help="USD file to render")
    p.add_argument("--output", "-o", required=True, metavar="PATTERN",
                   help="output image pattern, e.g. out/shot.####.exr")
    p.add_argument("--chunk", type=int, default=None, help="frames per chunk")
    p.add_argument("--priority", type=int, default=0, help="higher runs first (default 0)")
    p.add_argument("--name", default=None, help="job name shown in the monitor")
    p.add_argument("--json", action="store_true", help="print the job as JSON")
    p.add_argument("--wait", action="store_true",
                   help="wait for the job to finish; exit 1 unless it is done")
    add_record_options(p)  # the very flags of `hdjade record` (delegate/record_options.py)
    p.set_defaults(func=_run("submit"))
