"""``/healthz``'s verdict: disk space of the data folder and output roots, and whether
queued work progresses (``views.queue_progress``).

Who uses it: ``api.create_app``. ``ok`` → 200; ``degraded`` (a disk below
``min_free_bytes``) or ``stalled`` (jobs wait and no claim, frame or tile happened for
``stall_s``) → 503 with the reason.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

from .config import ServiceConfig
from .schemas import Health


def _free_bytes(path) -> int:
    """Free space of the disk holding ``path`` (its nearest existing folder)."""
    path = Path(path)
    while not path.exists() and path != path.parent:
        path = path.parent
    return shutil.disk_usage(path).free


def health(config: ServiceConfig, workers: int, queue_size: int, waiting: int,
            progress_at: float | None) -> Health:
    data = _free_bytes(config.data_path)
    outputs = min(_free_bytes(r) for r in config.roots("output"))
    problems = [f"{what} has {free / 2**20:.0f} MiB free (below "
                f"{config.min_free_bytes / 2**20:.0f} MiB)" for what, free in
                (("the data folder's disk", data), ("an output root's disk", outputs))
                if free < config.min_free_bytes]
    idle = None if progress_at is None else max(0.0, time.time() - progress_at)
    stalled = bool(waiting) and idle is not None and idle > config.stall_s
    if stalled:
        problems.append(f"stalled: {waiting} job(s) wait for a worker and nothing progressed "
                        f"(no claim, frame or tile) for {idle:.0f} s (limit {config.stall_s:g} s)")
    status = "stalled" if stalled else "degraded" if problems else "ok"
    return Health(ok=not problems, status=status, workers=workers, queue=queue_size,
                  waiting_jobs=waiting, idle_s=None if idle is None else round(idle, 1),
                  data_free_bytes=data, output_free_bytes=outputs,
                  min_free_bytes=config.min_free_bytes,
                  detail="; ".join(problems) if problems else None)
