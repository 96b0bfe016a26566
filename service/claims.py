"""Output claims: a live job owns its frame files.

Who calls it: ``jobs.Jobs`` (submit, retry, cancel) and ``leases.Leases`` (a job done or
failed). At submit a job must find every frame file free — nothing exists at its name
(another job's frame, a scene, notes, the service's own database: :func:`check_disk`) and
no other live job's frames have its names (:func:`claim`) — and claims them in the
transaction that creates it. A claim is one row per job and folder (a job's frames share
one folder), whatever the number of frames: the other live jobs in that folder are few,
their names are computed from their frame specs and compared in memory. The check and the
insert run under a lock on the folder (PostgreSQL: a transaction advisory lock on its
hash; SQLite: the database write lock every transaction takes), so two concurrent
submissions of the same files cannot both succeed. Claims are released when the job is
done, failed or canceled; its frames stay its own (their EXR headers name it), so a later
job still cannot replace them.
"""

from __future__ import annotations

import hashlib
import os

from sqlalchemy import delete, func, select, text

from .db import Database, FolderClaim, Job
from .errors import OutputConflict
from .outputs import open_existing
from .recording import JobFrames, stored_frames


def folder_hash(folder: str) -> str:
    return hashlib.sha256(folder.encode("utf-8", "surrogateescape")).hexdigest()


def check_disk(folder: str, names: list[str], roots) -> None:
    """OutputConflict naming the first frame file that exists (one directory listing)."""
    out = open_existing(folder, roots)
    if out is None:
        return
    with out:
        present = out.existing(names)
        if present:
            more = f" (and {len(present) - 1} more of the job's frame files)" \
                if len(present) > 1 else ""
            raise OutputConflict(out.owner(present[0]).describe(
                os.path.join(folder, present[0])) + more)


def claim(db: Database, s, job_id: str, frames: JobFrames, names: set[str] | None = None
          ) -> None:
    """Claim the job's folder inside the transaction ``s``; OutputConflict naming a frame
    file another live job claims."""
    key = folder_hash(frames.folder)
    if not db.is_sqlite:  # concurrent submissions to one folder take turns here
        s.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _lock_key(key)})
    others = s.execute(select(Job.id, Job.options_json).join(
        FolderClaim, FolderClaim.job_id == Job.id).where(
        FolderClaim.folder_hash == key, Job.id != job_id)).all()
    if others:
        mine = names if names is not None else {os.path.basename(p) for p in frames.paths()}
        for other_id, options_json in others:
            theirs = stored_frames(other_id, options_json)
            taken = next((p for p in theirs.paths() if os.path.basename(p) in mine), None)
            if taken is not None:
                raise OutputConflict(f"output {taken} is claimed by live job {other_id}")
    s.add(FolderClaim(job_id=job_id, folder_hash=key, folder=frames.folder))
    s.flush()


def release(s, job_id: str) -> None:
    s.execute(delete(FolderClaim).where(FolderClaim.job_id == job_id))


def claimed(s, job_id: str) -> int:
    return s.scalar(select(func.count()).select_from(FolderClaim)
                    .where(FolderClaim.job_id == job_id))


def _lock_key(digest: str) -> int:
    """A signed 64-bit advisory-lock key from a hex digest."""
    value = int(digest[:16], 16)
    return value - (1 << 64) if value >= 1 << 63 else value
