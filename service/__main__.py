"""``python -m service <command>``: the service subcommands without the render CLI
(``hdjade serve`` starts its local workers this way)."""

from __future__ import annotations

import argparse
import sys

from .commands import register


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m service",
                                     description="hdJade batch render service")
    parser.add_argument("--verbose", "-v", action="store_true", help="debug logging")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
