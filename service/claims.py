"""Output claims: a live job owns its frame files.

Who calls it: ``jobs.Jobs`` (submit, retry, cancel) and ``leases.Leases`` (a job done or
failed). At submit a job must find every frame file free — no other live job claims it and
nothing exists at its name (another job's frame, a scene, notes, the service's own
database) — and then claims them in the transaction that creates it; the table's primary
key (the path's hash) makes two concurrent submissions of the same files fail cleanly. A
job's claims are released when it is done, failed or canceled; its frames stay its own
(their EXR headers name it), so a later job still cannot replace them.
"""

from __future__ import annotations

import hashlib
import os
from collections import defaultdict

from sqlalchemy import delete, insert, select
from sqlalchemy.exc import IntegrityError

from .db import Database, OutputClaim
from .errors import OutputConflict
from .outputs import open_existing

_BATCH = 500  # hashes per IN (…) query


def path_hash(path: str) -> str:
    return hashlib.sha256(path.encode("utf-8", "surrogateescape")).hexdigest()


def check_free(db: Database, paths: list[str], roots) -> None:
    """OutputConflict naming the first frame file that is taken (on disk or claimed)."""
    by_folder = defaultdict(list)
    for path in paths:
        folder, name = os.path.split(path)
        by_folder[folder].append(name)
    for folder, names in by_folder.items():
        out = open_existing(folder, roots)
        if out is None:
            continue
        with out:
            present = out.existing(names)
            if present:
                more = f" (and {len(present) - 1} more of the job's frame files)" \
                    if len(present) > 1 else ""
                raise OutputConflict(out.owner(present[0]).describe(
                    os.path.join(folder, present[0])) + more)
    with db.read() as s:
        for i in range(0, len(paths), _BATCH):
            hashes = [path_hash(p) for p in paths[i:i + _BATCH]]
            row = s.execute(select(OutputClaim.job_id, OutputClaim.path)
                            .where(OutputClaim.path_hash.in_(hashes)).limit(1)).first()
            if row is not None:
                raise OutputConflict(f"output {row.path} is claimed by live job {row.job_id}")


def claim(s, job_id: str, paths) -> None:
    rows = [{"path_hash": path_hash(p), "job_id": job_id, "path": p} for p in paths]
    if not rows:
        return
    try:
        s.execute(insert(OutputClaim), rows)
        s.flush()
    except IntegrityError as e:  # a concurrent submission claimed one of them first
        raise OutputConflict(f"an output of job {job_id} was claimed by another live job "
                             "at the same moment; submit again") from e


def release(s, job_id: str) -> None:
    s.execute(delete(OutputClaim).where(OutputClaim.job_id == job_id))
