"""The render server's side of the pipe: the main loop of ``python -m service.render_job``
and the one warm job it holds (``render_server.py`` is the worker's side, and describes
the protocol).

Who runs it: ``render_server.RenderServer`` starts it (fork+exec, a socketpair's end as
``argv[1]``). It dies with its parent (``PR_SET_PDEATHSIG``), imports the renderer before
the first request, and answers each request with one reply; a frame drawn in tiles is
preceded by ``("progress", tiles_done, tiles_total)`` notes.
"""

from __future__ import annotations

import ctypes
import importlib
import logging
import math
import os
import signal
import sys
import time
import traceback
from multiprocessing.connection import Connection

from .errors import JobSpecError, StorageError, as_storage_error

log = logging.getLogger(__name__)
_PR_SET_PDEATHSIG = 1
TILE_NOTE_S = 0.25    # least time between two tile-progress messages of a frame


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
    job = _Job(record, recorder_cls, lambda done, total: conn.send(("progress", done, total)))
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
        except Exception as e:  # noqa: BLE001 - any other error goes back to the worker
            conn.send(("error", type(e).__name__, traceback.format_exc(limit=8)))
    job.close()


class _Job:
    """The render server's one warm job: its key, its Recorder, its input roots."""

    def __init__(self, record, recorder_cls, progress):
        self.record, self.recorder_cls, self.progress = record, recorder_cls, progress
        self.key, self.recorder = None, None
        self._next_note = 0.0

    def prepare(self, key: str, options: dict, policy: dict) -> tuple[int, int]:
        from delegate.usd.inputs import InputPolicy
        if key == self.key:
            return tuple(self.recorder.image_size())
        self.close()  # nothing of the previous job survives a switch or a failed load
        opts = _options(self.record, options)
        roots = tuple(policy.get("input_roots") or ())
        recorder = self.recorder_cls(opts, inputs=InputPolicy(roots), progress=self._tiles)
        try:
            size = tuple(recorder.image_size())
        except BaseException:
            recorder.close()
            raise
        self.key, self.recorder = key, recorder
        return size

    def _tiles(self, done: int, total: int) -> None:
        """Tile progress of a frame drawn in tiles, to the worker (at most ~4 a second)."""
        now = time.monotonic()
        if total > 1 and (done == total or now >= self._next_note):
            self._next_note = now + TILE_NOTE_S
            self.progress(done, total)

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
        finite = not math.isnan(time_code) and abs(time_code) < 1e300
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
