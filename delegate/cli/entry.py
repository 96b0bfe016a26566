"""The ``hdjade`` console script: as little as possible before ``main()``.

``run()`` (``[project.scripts]`` and ``python -m delegate``) limits OpenBLAS to one thread
before numpy is imported, dispatches to :func:`delegate.cli.main.main`, and after
``record`` leaves by ``os._exit`` once every frame is written, fsynced and renamed and the
Recorder is closed: the interpreter's teardown of pxr, numpy and the GL driver is tens of
ms of a one-frame process (docs/benchmarks.md). ``main()`` and the library always return."""

from __future__ import annotations

import os
import sys

# Commands after which the process leaves through os._exit (their outputs are complete
# and fsynced when main returns; nothing else of the process is wanted).
FAST_EXIT_COMMANDS = frozenset({"record"})
# Set HDJADE_NO_FAST_EXIT=1 to take the ordinary interpreter exit (tests compare both).
NO_FAST_EXIT_ENV = "HDJADE_NO_FAST_EXIT"
THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1"}


def command_of(argv: list[str]) -> str | None:
    """The subcommand: the first word that is not an option (as ``main`` decides)."""
    return next((a for a in argv if not a.startswith("-")), None)


def limit_threads(environ=os.environ) -> None:
    """OpenBLAS to one thread unless the caller chose; only before numpy is imported."""
    if "numpy" in sys.modules:
        return
    for key, value in THREAD_ENV.items():
        environ.setdefault(key, value)


def run(argv: list[str] | None = None) -> int:
    """Console entry point: ``hdjade …``."""
    argv = sys.argv[1:] if argv is None else list(argv)
    limit_threads()
    from .main import main
    rc = main(argv)
    if command_of(argv) in FAST_EXIT_COMMANDS and not os.environ.get(NO_FAST_EXIT_ENV):
        fast_exit(rc)
    return rc


def fast_exit(rc: int) -> None:
    """Flush what the process printed, then leave without the interpreter's teardown."""
    import logging
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):     # closed or broken pipe: nothing left to keep
            pass
    os._exit(rc)


if __name__ == "__main__":
    sys.exit(run())
