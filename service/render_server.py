"""The render server: a subprocess that owns the GL context, the opened stage and the warm
``Recorder``; the worker talks to it over a pipe.

Why a subprocess: a GL segfault, an out-of-memory kill or ``kill -9`` ends only this
process. The worker sees EOF on the pipe, raises :class:`RenderServerCrashed` (outcome:
retry) and starts a fresh server for the next chunk. It is a fresh interpreter
(``python -m service.render_server``, fork+exec: no GL state is ever inherited, and unlike
multiprocessing's spawn it does not re-import the caller's ``__main__``) talking over a
socketpair wrapped in ``multiprocessing.connection.Connection``. It asks the kernel to kill
it when its parent dies (``PR_SET_PDEATHSIG``), so an orphan never writes a stale frame.

Protocol (pickled tuples): ``("prepare", key, options)`` → ``("ok", (w, h))``;
``("render", key, time_code[, next_time_code])`` → ``("ok", stats)`` once the frame's
file is complete (with a next time code, that frame renders while this one is written);
``("close",)``. Failures answer
``("user_error", kind, message)`` for ``HdJadeError`` (outcome: fail the job) and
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

from .errors import RenderError, RenderFailed, RenderServerCrashed, RenderTimeout
from .recording import options_key

log = logging.getLogger(__name__)
DEFAULT_FACTORY = "delegate.record:Recorder"
_PR_SET_PDEATHSIG = 1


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

    def prepare(self, options: dict) -> tuple[int, int]:
        """Make the Recorder for ``options`` warm (reused when the options match);
        returns the image size."""
        key = options_key(options)
        if self._proc is not None and not self._alive():
            self._reset()
        if self._proc is not None and key == self._key:
            return self._size
        self._ensure_started()
        self._conn.send(("prepare", key, options))
        size = self._reply(self.start_timeout_s, "opening the stage")
        self._key, self._size = key, tuple(size)
        return self._size

    def render(self, time_code: float | None, timeout_s: float,
               next_time_code: float | None = None) -> dict:
        """Render one frame (None: USD's default time) and wait for its stats; with
        ``next_time_code`` the server renders that frame while this one is written."""
        time_code = math.nan if time_code is None else float(time_code)
        if self._key is None:
            raise RuntimeError("render() before prepare()")
        msg = ("render", self._key, time_code)
        if next_time_code is not None:
            msg += (float(next_time_code),)
        self._conn.send(msg)
        return self._reply(timeout_s, f"rendering t={time_code:g}")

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

    def _reply(self, timeout_s: float, doing: str):
        deadline = time.monotonic() + timeout_s
        while not self._conn.poll(0.25):
            if not self._alive() and not self._conn.poll(0):
                self._crashed(doing)
            if time.monotonic() > deadline:
                pid = self._proc.pid
                self.kill()
                raise RenderTimeout(f"render server (pid {pid}) timed out after "
                                    f"{timeout_s:g} s {doing}; killed")
        try:
            reply = self._conn.recv()
        except (EOFError, OSError):
            self._crashed(doing)
        status = reply[0]
        if status == "ok":
            return reply[1]
        if status == "user_error":
            raise RenderFailed(reply[1], reply[2])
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
    """Child main loop. Holds one warm Recorder (the last options prepared): a second GL
    context per process buys little and costs memory, and a job switch is rare in a chunk."""
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C goes to the worker; it closes us
    module, _, name = factory.partition(":")
    record = importlib.import_module(module)
    recorder_cls = getattr(record, name)
    from delegate.errors import HdJadeError
    _warm_imports()
    key, recorder = None, None
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            break
        if msg[0] == "close":
            break
        try:
            if msg[0] == "prepare":
                if msg[1] != key:
                    if recorder is not None:
                        recorder.close()
                    key, recorder = None, None
                    recorder = recorder_cls(_options(record, msg[2]))
                    key = msg[1]
                conn.send(("ok", tuple(recorder.image_size())))
            elif msg[0] == "render":
                conn.send(("ok", _plain(recorder.render_frame(*msg[2:4]))))
            else:
                conn.send(("error", "ProtocolError", f"unknown request {msg[0]!r}"))
        except HdJadeError as e:
            conn.send(("user_error", type(e).__name__, str(e)))
        except Exception as e:
            conn.send(("error", type(e).__name__, traceback.format_exc(limit=8)))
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
