"""Frame files: written only inside the output roots, only by the current lease holder, and
only where no other job's file or non-frame file is. Every operation is relative to one
directory handle opened from the root with ``O_NOFOLLOW``; temp names carry the attempt.
Who calls what, and the names: docs/service.md § service/outputs.py.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

from .errors import JobSpecError, PathNotAllowed

JOB_ATTRIBUTE = "hdjade:job"
TAG_LENGTH = 8
_TEMP = rf"\.[a-z0-9_]{{{TAG_LENGTH}}}\.tmp\.exr"
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC
_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC


@dataclass(frozen=True)
class Owner:
    """What sits at a frame's name: ``absent``, ``frame`` (an hdJade frame of ``job_id``)
    or ``foreign`` (anything else: a scene, notes, a link, a folder, another renderer's
    EXR)."""

    kind: str
    job_id: str | None = None

    def describe(self, path: str) -> str:
        if self.kind == "frame":
            return f"output {path} exists: a frame of job {self.job_id}"
        return f"output {path} exists and is not a frame written by this service"


class OutputFolder:
    """A verified handle on one output folder. Close it (or use ``with``)."""

    def __init__(self, fd: int, path: str):
        self.fd, self.path = fd, path

    @classmethod
    def open(cls, folder: str, roots, create: bool = True) -> OutputFolder:
        """Walk from the root holding ``folder`` (a real path) down to it; ``create``
        makes missing folders. None of its components may be a symbolic link."""
        root = _root_of(folder, roots)
        if create:
            os.makedirs(root, exist_ok=True)  # a configured root: trusted, made on demand
        fd = os.open(root, _DIR_FLAGS)
        rel = os.path.relpath(folder, root)
        for part in ([] if rel == "." else rel.split(os.sep)):
            try:
                child = _step(fd, part, folder, create)
            finally:
                os.close(fd)
            fd = child
        return cls(fd, folder)

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- writing (render server) ----------------------------------------------------
    @staticmethod
    def temp_name(name: str, tag: str) -> str:
        return f".{Path(name).stem}.{tag[:TAG_LENGTH]}.tmp.exr"

    def write_temp(self, temp: str, exr) -> None:
        """Write an ``OpenEXR.File`` to a new temp file in this folder and fsync it; on any
        error the temp file is removed."""
        fd = os.open(temp, _CREATE_FLAGS, 0o666, dir_fd=self.fd)  # umask applies
        try:
            with os.fdopen(fd, "wb") as stream:
                try:
                    exr.write(stream)
                except TypeError:  # OpenEXR < 3.4 writes to file names only
                    exr.write(_fd_path(stream.fileno()))
                stream.flush()
                os.fsync(stream.fileno())
        except BaseException:
            self.unlink(temp)
            raise

    # --- checking and publishing (worker) -------------------------------------------
    def owner(self, name: str) -> Owner:
        try:
            st = os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return Owner("absent")
        if not stat.S_ISREG(st.st_mode):
            return Owner("foreign")
        job = (self.header(name) or {}).get(JOB_ATTRIBUTE)
        return Owner("frame", str(job)) if job else Owner("foreign")

    def header(self, name: str) -> dict | None:
        """The EXR header of a regular file at ``name`` (never through a link), or None."""
        import OpenEXR
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=self.fd)
        except OSError:
            return None
        try:
            with OpenEXR.File(_fd_path(fd), header_only=True) as f:
                return dict(f.header())
        except Exception:  # noqa: BLE001 - not an EXR (a scene, notes), or a broken one
            return None
        finally:
            os.close(fd)

    def is_complete(self, name: str, size: tuple[int, int], aovs) -> bool:
        """The renderer's rule (the EXR parses with the expected size and channels), read
        through this handle (service outputs are EXR: validation.py)."""
        from delegate.io.exr import expected_channels, exr_is_complete
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=self.fd)
        except OSError:
            return False
        try:
            return bool(exr_is_complete(_fd_path(fd), size[0], size[1],
                                        expected_channels(tuple(aovs))))
        finally:
            os.close(fd)

    def replace(self, temp: str, name: str) -> None:
        os.replace(temp, name, src_dir_fd=self.fd, dst_dir_fd=self.fd)

    def unlink(self, name: str) -> None:
        try:
            os.unlink(name, dir_fd=self.fd)
        except FileNotFoundError:
            pass

    def remove_temps(self, names) -> int:
        """Remove the temp files any attempt left for these frame names (a killed render
        server, a stale holder)."""
        stems = {re.escape(Path(n).stem) for n in names}
        if not stems:
            return 0
        alternatives = "|".join(sorted(stems))
        pattern = re.compile(rf"\.(?:{alternatives}){_TEMP}\Z")
        found = [n for n in os.listdir(self.fd) if pattern.match(n)]
        for n in found:
            self.unlink(n)
        return len(found)

    def existing(self, names) -> list[str]:
        """Which of ``names`` exist in the folder (one directory listing)."""
        present = set(os.listdir(self.fd))
        return [n for n in names if n in present]


def open_existing(folder: str, roots) -> OutputFolder | None:
    """The folder's handle when it exists, else None (nothing can be in the way)."""
    try:
        return OutputFolder.open(folder, roots, create=False)
    except FileNotFoundError:
        return None


def _root_of(folder: str, roots) -> str:
    for root in sorted(roots, key=len, reverse=True):
        if folder == root or folder.startswith(root.rstrip(os.sep) + os.sep):
            return root
    raise PathNotAllowed("output", folder, tuple(roots))


def _step(fd: int, part: str, folder: str, create: bool) -> int:
    """Open the folder ``part`` inside ``fd``, never following a link."""
    try:
        return os.open(part, _DIR_FLAGS | os.O_NOFOLLOW, dir_fd=fd)
    except FileNotFoundError:
        if not create:
            raise
        try:
            os.mkdir(part, 0o777, dir_fd=fd)
        except FileExistsError:
            pass
        return os.open(part, _DIR_FLAGS | os.O_NOFOLLOW, dir_fd=fd)
    except OSError as e:
        if _is_link(fd, part):
            raise JobSpecError(f"output folder {folder}: {part!r} is a symbolic link "
                               "(replaced after submit?); frames are written only to "
                               "real folders inside the output roots") from e
        raise


def _is_link(fd: int, part: str) -> bool:
    try:
        return stat.S_ISLNK(os.stat(part, dir_fd=fd, follow_symlinks=False).st_mode)
    except OSError:
        return False


def _fd_path(fd: int) -> str:
    """A name for an open file that the kernel resolves to that very file (Linux)."""
    return f"/proc/self/fd/{fd}"
