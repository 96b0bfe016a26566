"""The ``hdjade`` console script: as little as possible before ``main()``.

``run()`` is what ``[project.scripts]`` and ``python -m delegate`` call. It only prepares
the process and dispatches to :func:`delegate.cli.main.main` (which parses exactly as
before); then, for ``record``, it leaves by ``os._exit`` once ``main`` has returned:

* **Threads:** a one-frame ``record`` does no BLAS work, but OpenBLAS starts one thread
  per core when numpy is imported; ``OPENBLAS_NUM_THREADS=1`` (unless the caller set it)
  is put in the environment before anything imports numpy.
* **Fast exit:** by the time ``main`` returns from ``record`` every frame has been written
  through ``atomic_write`` (written, fsynced, renamed into place) and the Recorder is
  closed (writer thread joined, GL objects and the context released). What the normal
  interpreter exit adds is the teardown of pxr's, numpy's and the GL driver's modules
  (tens of ms, measured by ``hdjade bench startup``), so the CLI skips it after
  flushing stdout, stderr and the logging handlers. Only this console entry does so:
  ``main()`` itself, the library and the service always return normally.
"""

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
