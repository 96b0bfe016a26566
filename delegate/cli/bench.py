"""``hdjade bench <name>``: benchmarks as sub-subcommands.

Sub-benches register in ``BENCHES`` (name → (help, add_arguments, run)); ``accuracy`` is
defined here; ``speed``, ``service`` and ``gallery`` are hooks for their owners: add an
entry with :func:`register_bench` from their module (imported in ``_load_optional``).
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Callable

BenchEntry = tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]
BENCHES: dict[str, BenchEntry] = {}
# Modules that may define more sub-benches (speed, service, gallery): each calls
# register_bench at import. Missing modules are skipped.
OPTIONAL_BENCH_MODULES = ("delegate.bench.speed", "delegate.bench.service", "delegate.bench.gallery")


def register_bench(name: str, help: str, add_arguments, run):
    BENCHES[name] = (help, add_arguments, run)


def _accuracy_args(p: argparse.ArgumentParser):
    p.add_argument("--quick", action="store_true",
                   help="reduced suite: 64², 256 spp, sphere + torus, front/back, skin1/marble")
    p.add_argument("--sizes", action="store_true",
                   help="object-size sweep instead: sphere r = 1–20 mm, back/grazing light, "
                        "every σ mapping (sizes.json, sizes.md)")
    p.add_argument("--out", required=True, type=Path, help="output folder (results.json, charts)")
    p.add_argument("--refresh-references", action="store_true",
                   help="re-render Mitsuba references even when cached")
    p.add_argument("--reference-cache", type=Path, default=None,
                   help="reference cache folder (default ~/.cache/hdjade/references or "
                        "$HDJADE_REFERENCE_CACHE)")


def _accuracy_run(args) -> int:
    from ..bench.accuracy import main_accuracy
    return main_accuracy(args.quick, args.out, args.refresh_references, args.reference_cache,
                         sizes=args.sizes)


register_bench("accuracy", "error against Mitsuba references, speed-vs-accuracy charts",
               _accuracy_args, _accuracy_run)


def _load_optional():
    for module in OPTIONAL_BENCH_MODULES:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise


def register(subparsers):
    _load_optional()
    bench = subparsers.add_parser("bench", help="benchmarks (accuracy, speed, ...)")
    sub = bench.add_subparsers(dest="bench", required=True)
    for name, (help_text, add_arguments, run) in BENCHES.items():
        p = sub.add_parser(name, help=help_text)
        add_arguments(p)
        p.set_defaults(func=run)
