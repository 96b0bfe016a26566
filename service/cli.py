"""Bodies of the service subcommands (argparse lives in ``commands.py``).

Client commands use only ``service.client`` (standard library); ``serve`` and ``worker``
import the engines when they run. A user error prints one line to stderr and returns 1.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys

from .client import Client, ServiceClientError

log = logging.getLogger(__name__)
_CONFIG_FLAGS = ("data_dir", "queue_url", "db_url", "queue_name", "lease_s", "heartbeat_s",
                 "reaper_s", "max_attempts", "frame_timeout_s", "prepare_timeout_s", "poll_s")


def serve(args) -> int:
    from .errors import ServiceError
    from .server import serve as run_server

    _logging(getattr(args, "verbose", False))
    try:
        limits = {k: getattr(args, k) for k in ("max_body_bytes", "http_header_timeout_s",
                                                "http_max_connections")}
        if args.min_free_mb is not None:
            limits["min_free_bytes"] = int(args.min_free_mb * 2**20)
        if args.stall_s is not None:
            limits["stall_s"] = args.stall_s
        config = _config(args, host=args.host, port=args.port, workers=args.workers,
                         token=args.token, default_chunk=args.default_chunk,
                         input_roots=tuple(args.root + args.input_root) or None,
                         output_roots=tuple(args.root + args.output_root) or None,
                         allowed_hosts=tuple(args.allow_host) or None, **limits)
        return run_server(config)
    except ServiceError as e:
        return _fail(e)


def worker(args) -> int:
    from .errors import ServiceError
    from .worker import Worker

    _logging(getattr(args, "verbose", False))
    try:
        w = Worker(_config(args), worker_id=args.worker_id)
    except ServiceError as e:
        return _fail(e)
    signal.signal(signal.SIGTERM, w.request_stop)
    signal.signal(signal.SIGINT, w.request_stop)
    log.info("worker %s on %s", w.id, w.config.resolved_queue_url)
    w.run()
    return 0


def submit(args) -> int:
    try:
        options = record_options(args)
    except SystemExit as e:  # argparse already printed its one-line usage error
        return int(e.code or 1)
    except Exception as e:  # noqa: BLE001 - any bad option is one line on stderr
        return _fail(e)
    client = _client(args)
    try:
        job_id = client.submit_options(options, chunk=args.chunk, priority=args.priority,
                                       name=args.name)
        job = client.job(job_id, frames=False)
        if args.wait:
            job = client.wait(job_id, poll_s=1.0, on_progress=_progress_to_stderr)
    except ServiceClientError as e:
        return _fail(e)
    if args.json:
        print(json.dumps(job, indent=2))
    else:
        print(f"submitted {job['frames_total']} frames of {options['usd_path']} "
              f"(priority {job['priority']}): {job['state']}")
        print(job_id)
    return 0 if (not args.wait or job["state"] == "done") else 1


def record_options(args) -> dict:
    """`hdjade submit` flags → RecordOptions by the record options' own definition
    (``delegate.record_options``, what `hdjade record` parses), so both commands accept
    exactly the same options; paths are made absolute here (client side)."""
    from delegate.record_options import options_from_namespace
    from delegate.settings import env_overrides

    from .recording import options_to_dict

    if args.sessionLayer:
        args.sessionLayer = os.path.abspath(args.sessionLayer)
    options = options_from_namespace(args, os.path.abspath(args.usd_path),
                                     os.path.abspath(args.output))
    data = options_to_dict(options)
    # The submitter's HDJADE_SET, stored with the job: the workers' never applies.
    data["environment"] = sorted(env_overrides().items())
    return data


def jobs(args) -> int:
    try:
        rows = _client(args).jobs(args.state)
    except ServiceClientError as e:
        return _fail(e)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'ID':12}  {'STATE':9} {'DONE':>9} {'PCT':>6} {'PRI':>4}  NAME")
    for j in rows:
        print(f"{j['id']:12}  {j['state']:9} {j['frames_done']:>4}/{j['frames_total']:<4} "
              f"{j['progress']:5.1f}% {j['priority']:>4}  {j['name']}")
    return 0


def job(args) -> int:
    client = _client(args)
    try:
        j = client.job(args.job_id)
        lines = client.log(args.job_id, args.log) if args.log else []
    except ServiceClientError as e:
        return _fail(e)
    if args.json:
        print(json.dumps(j, indent=2))
        return 0
    print(f"job {j['id']}  {j['name']}\nstate: {j['state']}  priority {j['priority']}  "
          f"{j['frames_done']}/{j['frames_total']} frames ({j['progress']:.1f}%)")
    if j["error"]:
        print(f"error: {j['error']}")
    print(f"{'FRAME':>5} {'TIME':>9}  {'STATE':9} {'MS':>7}  PATH")
    for f in j["frames"]:
        ms = f"{f['wall_ms']:.0f}" if f["wall_ms"] is not None else "-"
        t = "default" if f["time_code"] is None else f"{f['time_code']:g}"
        print(f"{f['index']:>5} {t:>9}  {f['state']:9} {ms:>7}  {f['path']}")
        for warning in f.get("warnings", []):
            print(f"      warning: {warning}")
    more = j["frames_total"] - len(j["frames"])
    if more > 0:
        print(f"… and {more} more frames (GET /api/jobs/{j['id']}/frames?offset=&limit=)")
    for e in lines:
        print(f"[{e['level']}] {e['source']}: {e['message']}")
    return 0


def control(args) -> int:
    try:
        state = getattr(_client(args), args.verb)(args.job_id)
    except ServiceClientError as e:
        return _fail(e)
    print(f"job {args.job_id}: {state}")
    return 0


def _config(args, **overrides):
    from .config import ServiceConfig
    values = {k: getattr(args, k, None) for k in _CONFIG_FLAGS}
    values.update(overrides)
    return ServiceConfig.from_env(**{k: v for k, v in values.items() if v is not None})


def _client(args) -> Client:
    return Client(args.server, token=args.token)


def _progress_to_stderr(job: dict) -> None:
    print(f"{job['state']} {job['frames_done']}/{job['frames_total']}", file=sys.stderr)


def _logging(verbose: bool) -> None:
    """Long-running commands log at INFO (``hdjade -v``: DEBUG) with timestamps."""
    root = logging.getLogger()
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root.handlers[:] = [handler]
    root.setLevel(logging.DEBUG if verbose else logging.INFO)
    logging.getLogger("huey").setLevel(logging.INFO if verbose else logging.WARNING)


def _fail(e: Exception) -> int:
    print(f"hdjade: {e}", file=sys.stderr)
    return 1
