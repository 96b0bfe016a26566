"""What kind of file a path is, found with ``os.stat`` and never ``open``: an input that is
a FIFO, a device or a socket would block a reader (or never end), so it is refused before
anything opens it (``usd/inputs.py``, ``texture_image.py``, the service's submit checks)."""

from __future__ import annotations

import os
import stat

_SPECIAL = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
            (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
            (stat.S_ISDIR, "a directory"))


def special_file(path: str) -> str | None:
    """What ``path`` is when it is not a regular file ("a FIFO (named pipe)", …); None for
    a regular file or a missing one (whoever opens it reports that)."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None
    return next((what for test, what in _SPECIAL if test(mode)), None)
