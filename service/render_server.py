"""The render server: a subprocess that owns the GL context, the opened stage and the warm
``Recorder``; the worker talks to it over a pipe. A crash ends only this process (outcome:
retry), a Recorder belongs to one job, and frames go to per-attempt temp files the worker
renames while it holds the lease.
Why a subprocess, isolation and the protocol: docs/service.md § service/render_server.py.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import socket
import subprocess
import sys
import time
from multiprocessing.connection import Connection

from .errors import (
    ChunkStopped,
    RenderError,
    RenderFailed,
    RenderServerCrashed,
    RenderTimeout,
    StorageError,
)
from .recording import options_key

log = logging.getLogger(__name__)
DEFAULT_FACTORY = "delegate.record:Recorder"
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
               interrupted=None, on_progress=None) -> dict:
        """Render one frame (None: USD's default time) to ``target``'s temp file and wait
        for its stats. ``interrupted()`` is polled meanwhile: when it returns an error
        (the job was canceled, the lease taken over) the server is killed at once — the
        frame in flight is abandoned — and that error is raised. ``on_progress(tiles_done,
        tiles_total)`` hears of each tile of a frame drawn in tiles."""
        time_code = math.nan if time_code is None else float(time_code)
        if self._key is None:
            raise RuntimeError("render() before prepare()")
        self._send(("render", self._key, time_code, target), f"rendering t={time_code:g}")
        return self._reply(timeout_s, f"rendering t={time_code:g}", interrupted, on_progress)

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
                [sys.executable, "-m", "service.render_job", str(fd), self.factory,
                 str(os.getpid())], pass_fds=(fd,), stdin=subprocess.DEVNULL)
        self._conn = Connection(parent.detach())
        log.info("render server started, pid %s", self._proc.pid)

    def _reply(self, timeout_s: float, doing: str, interrupted=None, on_progress=None):
        """The server's answer; meanwhile its ``("progress", done, total)`` messages go to
        ``on_progress``, and the deadline and ``interrupted()`` are checked."""
        deadline = time.monotonic() + timeout_s
        next_check = time.monotonic() + ABORT_POLL_S
        while True:
            if self._conn.poll(REPLY_POLL_S):
                try:
                    reply = self._conn.recv()
                except (EOFError, OSError):
                    self._crashed(doing)
                if reply[0] != "progress":
                    break
                if on_progress is not None:
                    on_progress(reply[1], reply[2])
            elif not self._alive() and not self._conn.poll(0):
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
