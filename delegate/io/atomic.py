"""Atomic file output: write to a temp file in the target's folder, fsync, ``os.replace``.

A reader never sees a partial file, and a failed write leaves nothing at the target
(nor a temp file). Frames get ordinary permissions (the umask), not mkstemp's 0600.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import OutputError


def atomic_write(path: str | os.PathLike, write, what: str) -> Path:
    """Call ``write(tmp_path)`` on a temp file beside ``path`` (same suffix, so writers
    that pick a format by extension work), then move it into place."""
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path}: output folder {path.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}",
                               dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except Exception as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OutputError):
            raise
        raise OutputError(f"{path}: cannot write {what}: {e}") from e
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
