"""Typed errors of the batch service, and the one outcome each maps to.

Every error a worker meets while running a chunk maps to exactly one :class:`Outcome`
(:func:`outcome_of`): retry the chunk, fail the job at once, or stop because the chunk
was taken away (cancelled, paused, lease lost, shutdown). The worker loop itself never
lets an exception escape.
"""

from __future__ import annotations

import enum
import errno
import os


class ServiceError(Exception):
    """Base of every error the service raises on purpose (one-line message)."""

    status = 500  # HTTP status the API answers with


class ConfigError(ServiceError):
    """The service configuration is invalid (bad URL, token missing on a public bind…)."""


class JobSpecError(ServiceError):
    """A submitted job is invalid: bad frame spec, unknown option, missing file."""

    status = 422


class PathNotAllowed(JobSpecError):
    """A job path resolves outside the configured input or output roots."""

    status = 403

    def __init__(self, kind: str, path: str, roots: tuple[str, ...]):
        super().__init__(f"{kind} path {path!r} is outside the allowed roots "
                         f"({', '.join(roots) or 'none configured'})")
        self.path = path


class IdempotencyMismatch(JobSpecError):
    """An Idempotency-Key already used for a job with a different body (422): the key names
    one submission, so it cannot create a second job or return the first for this one."""

    def __init__(self, key: str, job_id: str):
        super().__init__(f"Idempotency-Key {key[:64]!r} was used for job {job_id} with a "
                         "different body; send this job with a new key")
        self.job_id = job_id


class OutputConflict(JobSpecError):
    """An output file would replace a file that is not a frame of this job (another job's
    frame, a scene, notes…), or another live job has claimed the same output file."""

    status = 409


class RequestRejected(ServiceError):
    """A request the API refuses before reading it: bad Host header, body too large…"""

    def __init__(self, message: str, status: int):
        super().__init__(message)
        self.status = status


class StorageFull(ServiceError):
    """The state database could not store a submission (disk full): nothing was created."""

    status = 507


class StateUnavailable(ServiceError):
    """The state database failed mid-commit: the job may exist. Resubmitting with the same
    ``Idempotency-Key`` returns it instead of creating a second one."""

    status = 503


class JobNotFound(ServiceError):
    status = 404

    def __init__(self, job_id: str):
        super().__init__(f"no job {job_id[:60]!r}")
        self.job_id = job_id


class InvalidTransition(ServiceError):
    """A control request does not apply to the job's current state (resume a done job…)."""

    status = 409


class Unauthorized(ServiceError):
    status = 401


class LeaseLost(ServiceError):
    """The chunk's lease token no longer matches: another worker or a control request owns it."""


class ChunkStopped(ServiceError):
    """The chunk was cancelled, paused or failed elsewhere, or the worker is shutting down."""


class RenderServerCrashed(ServiceError):
    """The render-server subprocess died (GL segfault, kill -9, out of memory)."""

    def __init__(self, message: str, exitcode: int | None = None):
        super().__init__(message)
        self.exitcode = exitcode


class RenderTimeout(RenderServerCrashed):
    """A frame took longer than ``frame_timeout_s``; the render server was killed."""


class RenderError(ServiceError):
    """The renderer raised something other than an HdJadeError (a bug): retry on a fresh
    render server; the traceback goes to the worker's log."""


class RenderFailed(ServiceError):
    """The renderer rejected the job with a user error (HdJadeError): bad stage, camera…"""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


class StorageError(ServiceError):
    """Writing a frame failed for a reason of the storage (disk full, quota, permission,
    read-only file system): the same outcome for every one of them — fail the job at once
    with the reason (its finished frames stay; ``hdjade retry`` after fixing the storage)."""

    def __init__(self, message: str, code: str):
        super().__init__(message)
        self.code = code


# errno values that describe the storage, not the frame: StorageError, never a retry.
STORAGE_ERRNOS = {errno.ENOSPC: "ENOSPC", errno.EDQUOT: "EDQUOT", errno.EROFS: "EROFS",
                  errno.EACCES: "EACCES", errno.EPERM: "EPERM", errno.EFBIG: "EFBIG"}
_STORAGE_TEXT = {code: os.strerror(n).lower() for n, code in STORAGE_ERRNOS.items()}


def storage_code(exc: BaseException) -> str | None:
    """The storage errno name of ``exc`` (an OSError, or a foreign error whose message
    carries the strerror text, as OpenEXR's do), or None."""
    if isinstance(exc, OSError) and exc.errno in STORAGE_ERRNOS:
        return STORAGE_ERRNOS[exc.errno]
    text = str(exc).lower()
    return next((code for code, words in _STORAGE_TEXT.items() if words in text), None)


def as_storage_error(exc: BaseException, what: str) -> StorageError | None:
    """``StorageError("<what>: No space left on device (ENOSPC)")`` or None."""
    code = storage_code(exc)
    if code is None:
        return None
    number = next(n for n, c in STORAGE_ERRNOS.items() if c == code)
    return StorageError(f"{what}: {os.strerror(number)} ({code})", code)


class Outcome(enum.Enum):
    RETRY = "retry"          # requeue the chunk (attempts permitting), resume from valid frames
    FAIL = "fail"            # fail the job now with the error message; retrying cannot help
    STOPPED = "stopped"      # not ours any more: cancelled, paused, lease lost or shutdown


def outcome_of(exc: BaseException) -> Outcome:
    if isinstance(exc, (LeaseLost, ChunkStopped)):
        return Outcome.STOPPED
    if isinstance(exc, (RenderFailed, JobSpecError, StorageError)):
        return Outcome.FAIL
    if storage_code(exc) is not None:  # an OSError the code did not wrap: same outcome
        return Outcome.FAIL
    try:  # renderer errors raised in-process (immediate mode) are user errors too
        from delegate.errors import HdJadeError
    except ImportError:  # pragma: no cover - delegate is always importable in the repo
        HdJadeError = ()
    if HdJadeError and isinstance(exc, HdJadeError):
        return Outcome.FAIL
    return Outcome.RETRY
