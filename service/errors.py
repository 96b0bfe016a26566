"""Typed errors of the batch service, and the one outcome each maps to.

Every error a worker meets while running a chunk maps to exactly one :class:`Outcome`
(:func:`outcome_of`): retry the chunk, fail the job at once, or stop because the chunk
was taken away (cancelled, paused, lease lost, shutdown). The worker loop itself never
lets an exception escape.
"""

from __future__ import annotations

import enum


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


class JobNotFound(ServiceError):
    status = 404

    def __init__(self, job_id: str):
        super().__init__(f"no job {job_id!r}")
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


class Outcome(enum.Enum):
    RETRY = "retry"          # requeue the chunk (attempts permitting), resume from valid frames
    FAIL = "fail"            # fail the job now with the error message; retrying cannot help
    STOPPED = "stopped"      # not ours any more: cancelled, paused, lease lost or shutdown


def outcome_of(exc: BaseException) -> Outcome:
    if isinstance(exc, (LeaseLost, ChunkStopped)):
        return Outcome.STOPPED
    if isinstance(exc, (RenderFailed, JobSpecError)):
        return Outcome.FAIL
    try:  # renderer errors raised in-process (immediate mode) are user errors too
        from delegate.errors import HdJadeError
    except ImportError:  # pragma: no cover - delegate is always importable in the repo
        HdJadeError = ()
    if HdJadeError and isinstance(exc, HdJadeError):
        return Outcome.FAIL
    return Outcome.RETRY
