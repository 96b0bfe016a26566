"""``hdjade`` command line: ``main(argv=None) -> int``.

A user error (any ``HdJadeError``) prints one line to stderr and exits 1; ``--verbose``
shows the traceback.
"""

from __future__ import annotations

import argparse
import logging
import sys

from ..errors import HdJadeError


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The full parser; for a ``record`` command line only ``record`` is registered, so
    rendering never imports the bench, service or scene modules (start-up time)."""
    p = argparse.ArgumentParser(prog="hdjade", description="hdJade: USD translucency renderer")
    p.add_argument("--verbose", "-v", action="store_true", help="debug logging and tracebacks")
    p.add_argument("--version", action=_VersionAction, nargs=0,
                   help="show program's version number and exit")
    sub = p.add_subparsers(dest="command", required=True)
    from . import record
    rec = sub.add_parser("record", help="render a USD file to EXR frames (usdrecord-style)")
    record.record_parser(rec)
    rec.set_defaults(func=record.run_record)
    if _command(argv) != "record":
        _register_optional(sub)
    return p


class _VersionAction(argparse.Action):
    """``--version``: the version is looked up only when asked (importlib.metadata costs
    ~12 ms of every start-up)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"hdjade {_version()}", file=sys.stdout)
        parser.exit()


def _version() -> str:
    """The installed distribution's version, else the package's own (a source checkout)."""
    from importlib import metadata

    from .. import __version__
    try:
        return metadata.version("hdjade")
    except metadata.PackageNotFoundError:
        return __version__


def _command(argv: list[str] | None) -> str | None:
    """The subcommand named on the command line (the first word not an option)."""
    return next((a for a in (argv or []) if not a.startswith("-")), None)


def _register_optional(sub):
    """Subcommands living in other modules (bench, scenes, import, service)."""
    import importlib
    for module in ("delegate.cli.bench", "delegate.cli.scenes", "service.commands"):
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:  # the package is not installed (service extras)
            if e.name is None or not (module + ".").startswith(e.name + "."):
                raise
            continue
        mod.register(sub)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    verbose = "--verbose" in argv or "-v" in argv
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING,
                        format="hdjade: %(levelname)s: %(message)s")
    args = build_parser(argv).parse_args(argv)
    args.argv = list(argv)          # the command line as given (bench --doc writes it)
    try:
        return int(args.func(args) or 0)
    except HdJadeError as e:
        if verbose:
            raise
        print(f"hdjade: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("hdjade: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
