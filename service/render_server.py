"""The render server: a subprocess that owns the GL context, the opened stage and the warm
``Recorder``; the worker talks to it over a pipe.

Why a subprocess: a GL segfault, an out-of-memory kill or ``kill -9`` ends only this
process. The worker sees EOF on the pipe, raises :class:`RenderServerCrashed` (outcome:
retry) and starts a fresh server for the next chunk. It is a fresh interpreter
(``python -m service.render_server``, fork+exec: no GL state is ever inherited, and unlike
multiprocessing's spawn it does not re-import the caller's ``__main__``) talking over a
socketpair wrapped in ``multiprocessing.connection.Connection``. It asks the kernel to kill
it when its parent dies (``PR_SET_PDEATHSIG``), so an orphan never writes a stale frame.

Per-job isolation: a Recorder belongs to one job (its key is the job id plus its options).
Preparing another job first closes the warm one; a failed prepare leaves no Recorder and no
key on either side, so the next job — on this very server — starts clean. The Recorder is
given the job's input roots (``delegate.usd.inputs.InputPolicy``): every layer the stage
composes is checked before USD opens it (none outside, no FIFO or device, is even
opened), every layer and asset the stage uses before the first frame, and every MaterialX
document, include and texture before the reader opens it.

Frames are written to a per-attempt temp file in a verified folder handle
(``outputs.OutputFolder``); the worker renames them into place only while it holds the
lease. Protocol (pickled tuples): ``("prepare", key, options, policy)`` → ``("ok", (w,
h))``; ``("render", key, time_code, target)`` → ``("ok", stats)`` (``stats["temp"]``: the
temp file's name); ``("close",)``. Failures answer ``("user_error", kind, message)`` for
``HdJadeError`` and job-spec errors (outcome: fail the job), ``("storage_error", code,
message)`` for disk full and permission errors (fail the job, the reason named) and
``("error", kind, traceback)`` for anything else (outcome: retry).
"""

from __future__ import annotations

import ctypes
import importlib
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import time
import traceback
from multiprocessing.connection import Connection

from .errors import (ChunkStopped, JobSpecError, RenderError, RenderFailed,
                     RenderServerCrashed, RenderTimeout, StorageError, as_storage_error)
from .recording import options_key

log = logging.getLogger(__name__)
DEFAULT_FACTORY = "delegate.record:Recorder"
_PR_SET_PDEATHSIG = 1
REPLY_POLL_S = 0.25   # how often a wait for the server checks that it still lives
ABORT_POLL_S = 0.25   # how often a frame in flight asks whether it should be abandoned


class RenderServer:
    """Parent-side handle. Owned by one worker (one thread); the worker calls ``close()``.
    ``factory`` is the import path of the Recorder class (the real one unless a test says)."""

    def __init__(self, factory: str = DEFAULT_FACTORY, start_timeout_s: float = 120.0):
        self.factory = factory
        self.start_timeout_s = start_timeout_s
        self._proc = None
        self._conn = None
        self._key: str | None = None
        self._size: tuple[int, int] | None = None

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._alive() else None

    def _alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def start(self) -> None:
        """Start the process now (it imports the renderer while the worker waits for work),
        so the first chunk does not pay for interpreter start and imports."""
        self._ensure_started()

    def prepare(self, options: dict, job_id: str = "", policy: dict | None = None,
                timeout_s: float | None = None, interrupted=None) -> tuple[int, int]:
        """Make the Recorder of this job warm (reused for its next chunks); returns the
        image size. ``policy`` holds the job's input roots. Opening the stage is a phase
        of its own: killed after ``timeout_s`` (default ``start_timeout_s``), or at once
        when ``interrupted()`` says so — a stage stuck in ``open()`` (a slow mount) frees
        the worker as a frame in flight does."""
        key = options_key(options, job_id)
        if self._proc is not None and not self._alive():
            self._reset()
        if self._proc is not None and key == self._key:
            return self._size
        self._ensure_started()
        self._key = self._size = None  # until the server says this job is loaded
        self._send(("prepare", key, options, policy or {}), "opening the stage")
        size = self._reply(timeout_s or self.start_timeout_s, "opening the stage",
                           interrupted)
        self._key, self._size = key, tuple(size)
        return self._size

    def render(self, time_code: float | None, timeout_s: float, target: dict,
               interrupted=None) -> dict:
        """Render one frame (None: USD's default time) to ``target``'s temp file and wait
        for its stats. ``interrupted()`` is polled meanwhile: when it returns an error
        (the job was canceled, the lease taken over) the server is killed at once — the
        frame in flight is abandoned — and that error is raised."""
        time_code = math.nan if time_code is None else float(time_code)
        if self._key is None:
            raise RuntimeError("render() before prepare()")
        self._send(("render", self._key, time_code, target), f"rendering t={time_code:g}")
        return self._reply(timeout_s, f"rendering t={time_code:g}", interrupted)

    def _send(self, message, doing: str) -> None:
        """Send a request; a server that died since the last reply (the pipe is broken)
        is reported as the crash it is, with its exit signal, not as an OSError."""
        try:
            self._conn.send(message)
        except OSError:
            self._crashed(doing)

    def close(self) -> None:
        if self._proc is None:
            return
        try:
            self._conn.send(("close",))
            self._proc.wait(10)
        except (OSError, EOFError, subprocess.TimeoutExpired):
            pass
        self.kill()

    def kill(self) -> None:
        if self._alive():
            self._proc.kill()
            self._proc.wait(5)
        self._reset()

    def _ensure_started(self) -> None:
        if self._proc is not None:
            return
        parent, child = socket.socketpair()
        with child:
            fd = child.fileno()
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "service.render_server", str(fd), self.factory,
                 str(os.getpid())], pass_fds=(fd,), stdin=subprocess.DEVNULL)
        self._conn = Connection(parent.detach())
        log.info("render server started, pid %s", self._proc.pid)

    def _reply(self, timeout_s: float, doing: str, interrupted=None):
        deadline = time.monotonic() + timeout_s
        next_check = time.monotonic() + ABORT_POLL_S
        while not self._conn.poll(REPLY_POLL_S):
            if not self._alive() and not self._conn.poll(0):
                self._crashed(doing)
            if time.monotonic() > deadline:
                pid = self._proc.pid
                self.kill()
                raise RenderTimeout(f"render server (pid {pid}) timed out after "
                                    f"{timeout_s:g} s {doing}; killed")
            if interrupted is not None and time.monotonic() >= next_check:
                next_check = time.monotonic() + ABORT_POLL_S
                reason = interrupted()
                if reason is not None:
                    self.kill()
                    raise reason if isinstance(reason, Exception) else ChunkStopped(str(reason))
        try:
            reply = self._conn.recv()
        except (EOFError, OSError):
            self._crashed(doing)
        status = reply[0]
        if status == "ok":
            return reply[1]
        if status == "user_error":
            raise RenderFailed(reply[1], reply[2])
        if status == "storage_error":
            raise StorageError(reply[2], reply[1])
        log.error("render server error while %s:\n%s", doing, reply[2])
        last = reply[2].strip().splitlines()[-1] if reply[2].strip() else reply[1]
        raise RenderError(f"renderer error while {doing}: {last}")

    def _crashed(self, doing: str):
        proc = self._proc
        try:
            code = proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait(5)
        how = (f"killed by signal {signal.Signals(-code).name}" if code is not None and code < 0
               else f"exited with status {code}")
        self._reset()
        raise RenderServerCrashed(f"render server (pid {proc.pid}) {how} while {doing}", code)

    def _reset(self) -> None:
        if self._conn is not None:
            self._conn.close()
        self._proc = self._conn = None
        self._key = self._size = None


def serve(conn, factory: str, parent_pid: int) -> None:
    """Child main loop. Holds one warm Recorder (the last job prepared): a second GL
    context per process buys little and costs memory, and a job switch is rare in a chunk."""
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C goes to the worker; it closes us
    module, _, name = factory.partition(":")
    record = importlib.import_module(module)
    recorder_cls = getattr(record, name)
    from delegate.errors import HdJadeError
    _warm_imports()
    job = _Job(record, recorder_cls)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            break
        if msg[0] == "close":
            break
        try:
            if msg[0] == "prepare":
                conn.send(("ok", job.prepare(msg[1], msg[2], msg[3])))
            elif msg[0] == "render":
                conn.send(("ok", job.render(msg[1], msg[2], msg[3])))
            else:
                conn.send(("error", "ProtocolError", f"unknown request {msg[0]!r}"))
        except (HdJadeError, JobSpecError) as e:
            conn.send(("user_error", type(e).__name__, str(e)))
        except StorageError as e:
            conn.send(("storage_error", e.code, str(e)))
        except Exception as e:
            conn.send(("error", type(e).__name__, traceback.format_exc(limit=8)))
    job.close()


class _Job:
    """The render server's one warm job: its key, its Recorder, its input roots."""

    def __init__(self, record, recorder_cls):
        self.record, self.recorder_cls = record, recorder_cls
        self.key, self.recorder = None, None

    def prepare(self, key: str, options: dict, policy: dict) -> tuple[int, int]:
        from delegate.usd.inputs import InputPolicy
        if key == self.key:
            return tuple(self.recorder.image_size())
        self.close()  # nothing of the previous job survives a switch or a failed load
        opts = _options(self.record, options)
        roots = tuple(policy.get("input_roots") or ())
        recorder = self.recorder_cls(opts, inputs=InputPolicy(roots))
        try:
            size = tuple(recorder.image_size())
        except BaseException:
            recorder.close()
            raise
        self.key, self.recorder = key, recorder
        return size

    def render(self, key: str, time_code: float, target: dict) -> dict:
        """Render and write the frame's temp file; the worker publishes it."""
        from delegate.io.exr import exr_file

        from .outputs import OutputFolder
        if key != self.key or self.recorder is None:
            raise RuntimeError("render request for a job that is not prepared")
        t0 = time.perf_counter()
        frame = self.recorder.render(time_code)
        frame.metadata["hdjade:job"] = target["job"]  # whose frame this file is
        settings = self.recorder.settings
        try:
            with OutputFolder.open(target["folder"], target["roots"]) as out:
                out.write_temp(target["temp"], exr_file(frame, settings.exr_type,
                                                        settings.exr_compression))
        except (OSError, RuntimeError) as e:  # OpenEXR reports a failed write as RuntimeError
            storage = as_storage_error(e, f"output folder {target['folder']}")
            if storage is not None:
                raise storage from e
            raise
        stats = _plain(frame.stats)
        finite = time_code == time_code and abs(time_code) < 1e300
        stats.update(temp=target["temp"], time=time_code if finite else None,
                     wall_ms=round((time.perf_counter() - t0) * 1e3, 3),
                     warnings=[str(w) for w in getattr(self.recorder, "warnings", ())])
        return stats

    def close(self) -> None:
        recorder, self.key, self.recorder = self.recorder, None, None
        if recorder is not None:
            recorder.close()


# What Recorder.__init__ imports (delegate/record.py): loaded before the first request.
_WARM_MODULES = ("pxr.Usd", "pxr.UsdGeom", "pxr.UsdShade", "pxr.UsdLux", "moderngl",
                 "delegate.render.renderer", "delegate.usd.scene_delegate", "delegate.usd.stage",
                 "delegate.io.exr")


def _warm_imports() -> None:
    for name in _WARM_MODULES:
        try:
            importlib.import_module(name)
        except ImportError as e:  # the Recorder will report it properly when it is used
            log.debug("warm import of %s failed: %s", name, e)


def _options(record, data: dict):
    from .recording import options_from_dict
    return options_from_dict(data, record)


def _plain(stats) -> dict:
    return {k: (v if isinstance(v, (int, float, str, bool, type(None))) else str(v))
            for k, v in dict(stats or {}).items()}


def _die_with_parent(parent_pid: int) -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: rely on EOF on the pipe
        pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


if __name__ == "__main__":
    serve(Connection(int(sys.argv[1])), sys.argv[2], int(sys.argv[3]))
