"""``hdjade bench <name>``: benchmarks as sub-subcommands.

Sub-benches register in ``BENCHES`` (name → (help, add_arguments, report)); ``accuracy``,
``speed`` and ``startup`` are defined here; the modules of ``OPTIONAL_BENCH_MODULES``
declare theirs as a module constant ``BENCH = (name, help, add_arguments, report)``.
``report(args)`` runs the bench and returns its text (the library never imports the CLI
and never prints); the CLI prints it and, with ``--doc PAGE``, writes it into the page's
``bench:NAME`` block beside the command line (``delegate/bench/doc_block.py``).
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys
from collections.abc import Callable
from pathlib import Path

BenchEntry = tuple[str, Callable[[argparse.ArgumentParser], None],
                   Callable[[argparse.Namespace], str]]
BENCHES: dict[str, BenchEntry] = {}
# Modules that declare more sub-benches (their ``BENCH``). Missing modules are skipped.
OPTIONAL_BENCH_MODULES = ("delegate.bench.service", "delegate.bench.gallery",
                          "delegate.bench.subsurface", "delegate.bench.skinning",
                          "delegate.bench.plan")


def register_bench(name: str, help: str, add_arguments, report):
    BENCHES[name] = (help, add_arguments, report)


def _accuracy_args(p: argparse.ArgumentParser):
    p.add_argument("--quick", action="store_true",
                   help="reduced suite: 64², 256 spp, sphere + torus, front/back, skin1/marble")
    p.add_argument("--sizes", action="store_true",
                   help="object-size sweep instead: sphere r = 1–20 mm, back/grazing light, "
                        "every σ mapping (sizes.json, sizes.md)")
    p.add_argument("--assets", action="store_true",
                   help="only the Stanford bunny and dragon cases (front/back, skin1/marble; "
                        "needs ../shared/assets) at the chosen suite's size and methods")
    p.add_argument("--figures", action="store_true",
                   help="scanned figures at user sizes (bunny 10 cm, dragon 15 cm; front/back; "
                        "skin1/ketchup/marble) against 256² Mitsuba references (needs "
                        "../shared/assets; references take minutes each unless cached)")
    p.add_argument("--looks", action="store_true",
                   help="the look-dev suite: user-authored scenes (local lights, domes, floor "
                        "and corner, two objects, ten media, three sizes) against committed "
                        "Mitsuba references, ours vs direct-only, with the acceptance bars "
                        "(needs ../shared/assets)")
    p.add_argument("--summary", action="store_true",
                   help="--looks: report one row per case (figure pixels, default against "
                        "direct-only, the bars) instead of the full table")
    p.add_argument("--spp", type=lambda v: tuple(int(x) for x in v.split(",")), default=(4096,),
                   help="--figures: reference samples per pixel; a comma list takes the first "
                        "cached one per case (e.g. 4096,1024)")
    p.add_argument("--cases", default=None,
                   help="--figures: comma list of figure/light/material, e.g. bunny/back/skin1; "
                        "--looks: comma list of case names, e.g. sphere_back,dome_white")
    p.add_argument("--boundary", default="null", choices=("null", "roughdielectric"),
                   help="--figures: the reference's boundary (roughdielectric: the η = 1.3 "
                        "bracket, GGX α 0.1, with the seed's refraction readings as methods)")
    p.add_argument("--no-render", action="store_true",
                   help="--figures, --looks: never path trace; cases without a cached "
                        "reference are skipped (the look references are committed; "
                        "scenes/reference/make_references.py --looks renders missing ones)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (results.json, charts); "
                        "--figures: default bench_out/figures, --looks: bench_out/looks")
    p.add_argument("--refresh-references", action="store_true",
                   help="re-render Mitsuba references even when cached")
    p.add_argument("--reference-cache", type=Path, default=None,
                   help="reference cache folder (default ~/.cache/hdjade/references or "
                        "$HDJADE_REFERENCE_CACHE)")


def _accuracy_report(args) -> str:
    import time

    from ..errors import HdJadeError
    t0 = time.perf_counter()
    if args.figures:
        return _figures_report(args)
    if args.looks:
        return _looks_run(args)
    if args.out is None:
        raise HdJadeError("bench accuracy: --out is required (except with --figures)")
    out = Path(args.out)
    if args.sizes:
        from ..bench.sizes import run_size_sweep, size_table
        records = run_size_sweep(out, args.reference_cache, args.refresh_references, log=print)
        report, text = out / "sizes.md", size_table(records)
    else:
        from ..bench.accuracy import SuiteConfig, run_suite
        from ..bench.report import suite_tables
        config = SuiteConfig.quick() if args.quick else SuiteConfig.full()
        if args.assets:
            import dataclasses

            from ..bench.scenes import available_assets
            if not available_assets():
                raise HdJadeError("--assets: no suite asset found under ../shared/assets")
            config = dataclasses.replace(config, scenes=(), assets=available_assets())
        records = run_suite(config, out, args.reference_cache, args.refresh_references, log=print)
        report, text = out / "report.md", suite_tables(records)
    print(f"{len(records)} records in {time.perf_counter() - t0:.0f} s → {report}")
    return text


def _figures_report(args) -> str:
    from ..bench.accuracy import BRACKET_METHODS, run_figures
    from ..bench.figure_report import figure_summary
    from ..bench.figures import LIGHT_ANGLES, MATERIALS, available_figures
    from ..errors import HdJadeError
    cases = None
    if args.cases:
        cases = [tuple(c.split("/")) for c in args.cases.split(",")]
        for c in cases:
            if len(c) != 3 or c[1] not in LIGHT_ANGLES or c[2] not in MATERIALS:
                raise HdJadeError(f"--cases: {'/'.join(c)!r} is not figure/light/material "
                                  f"(lights {', '.join(LIGHT_ANGLES)}; materials "
                                  f"{', '.join(MATERIALS)})")
    figures = available_figures()
    missing = sorted({c[0] for c in cases or []} - set(figures))
    if not figures or missing:
        raise HdJadeError(f"--figures: figure asset(s) {', '.join(missing) or 'bunny, dragon'} "
                          "not found under ../shared/assets")
    if cases is None:
        from ..bench.figures import all_cases
        cases = [c for c in all_cases() if c[0] in figures]
    out = Path(args.out or "bench_out/figures")
    spp = args.spp if len(args.spp) > 1 else args.spp[0]
    records = run_figures(out, cases, spp, cache_dir=args.reference_cache,
                          allow_render=not args.no_render, refresh=args.refresh_references,
                          log=print, boundary=args.boundary,
                          methods=BRACKET_METHODS if args.boundary != "null" else None)
    print(f"{len(records)} records → {out / 'report.md'}")
    return figure_summary(records)


def _looks_run(args) -> str:
    from ..bench.figures import available_figures
    from ..bench.look_report import write_look_outputs
    from ..bench.look_score import run_looks
    from ..bench.looks import BASE_FIGURE, LOOK_CASES
    from ..errors import HdJadeError
    cases = args.cases.split(",") if args.cases else None
    unknown = sorted(set(cases or ()) - set(LOOK_CASES))
    if unknown:
        raise HdJadeError(f"--looks --cases: unknown case(s) {', '.join(unknown)} "
                          f"(known: {', '.join(LOOK_CASES)})")
    if BASE_FIGURE not in available_figures():
        raise HdJadeError(f"--looks: the {BASE_FIGURE} asset is not under ../shared/assets")
    out = Path(args.out or "bench_out/looks")
    records, strips = run_looks(out, cases, allow_render=not args.no_render,
                                refresh=args.refresh_references, log=print)
    write_look_outputs(records, strips, out)
    print(f"{len(records)} records → {out / 'report.md'}")
    return (out / ("summary.md" if args.summary else "report.md")).read_text()


register_bench("accuracy", "error against Mitsuba references, speed-vs-accuracy charts",
               _accuracy_args, _accuracy_report)


def _speed_args(p: argparse.ArgumentParser):
    from ..bench.speed import ASSETS
    p.add_argument("--asset", default="dragon", choices=sorted(ASSETS))
    p.add_argument("--size", type=int, default=512, help="image size (square), default 512")
    p.add_argument("--frames", type=int, default=7, help="timed frames per mode")
    p.add_argument("--pixel-samples", type=int, default=1, help="supersampling per axis")
    p.add_argument("--skip-animation", action="store_true", help="only the per-pass table")
    p.add_argument("--skip-frame-cost", action="store_true",
                   help="skip the frame-cost rows (plain pass vs pyrender, outside-GL share, "
                        "8 lights vs 1)")
    p.add_argument("--big", action="store_true",
                   help="add big frames: 4×2048², 4096², 8192² (one process each, minutes)")
    p.add_argument("--huge", action="store_true", help="with --big: also 16384² (~10 min)")
    p.add_argument("--startup-baseline", metavar="CHECKOUT", default=None,
                   help="add the record start-up row against this checkout "
                        "(git worktree add /tmp/old <commit>)")
    p.add_argument("--out", default=None, help="folder for speed_*.json")


def _speed_report(args) -> str:
    import json

    from ..bench.animation import format_animation, run_animation_bench
    from ..bench.speed import format_speed, run_speed_bench
    from ..errors import HdJadeError
    try:
        results = run_speed_bench(args.out, args.asset, args.size, args.frames, args.pixel_samples)
    except FileNotFoundError as e:
        raise HdJadeError(str(e)) from e
    parts, extra = [format_speed(results)], {}
    if not args.skip_animation:
        extra["animation"] = anim = run_animation_bench(args.size, args.frames)
        parts.append(format_animation(anim))
    if not args.skip_frame_cost:
        from ..bench.frame_cost import format_frame_cost, run_frame_cost_bench
        extra["frame_cost"] = cost = run_frame_cost_bench(args.asset, args.size, args.frames,
                                                          args.pixel_samples)
        parts.append(format_frame_cost(cost))
    if args.big:
        from ..bench.bigframe import format_big_frames, run_big_frames
        extra["big"] = big = run_big_frames(args.asset, args.huge)
        parts.append(format_big_frames(big))
    if args.startup_baseline:
        from ..bench.startup import format_startup, run_startup_bench
        extra["startup"] = start = run_startup_bench(args.startup_baseline)
        parts.append(format_startup(start))
    if args.out:
        for name, data in extra.items():
            (Path(args.out) / f"speed_{name}.json").write_text(json.dumps(data, indent=1))
    return "\n\n".join(parts)


register_bench("speed", "ms per frame: direct-only vs translucency per pass, animated shots",
               _speed_args, _speed_report)


def _startup_args(p: argparse.ArgumentParser):
    from ..bench.startup import DEFAULT_CASES, MODES
    p.add_argument("--baseline", required=True, metavar="CHECKOUT",
                   help="the checkout to compare with (git worktree add /tmp/old <commit>)")
    p.add_argument("--case", action="append", default=None, metavar="SCENE:WIDTH",
                   help="a scene (path, or a name under scenes/) and image width; repeatable "
                        f"(default: {', '.join(f'{s}:{w}' for s, w in DEFAULT_CASES)})")
    p.add_argument("--repeats", type=int, default=9, help="timed processes per checkout, "
                   "mode and case (median)")
    p.add_argument("--modes", default=",".join(MODES),
                   help=f"comma list of {', '.join(MODES)} (compiled modules, or none cached)")
    p.add_argument("--out", default=None, type=Path, help="folder for startup.json")


def _startup_report(args) -> str:
    import json

    from ..bench.startup import DEFAULT_CASES, MODES, format_startup, run_startup_bench
    from ..errors import HdJadeError
    modes = tuple(m.strip() for m in args.modes.split(",") if m.strip())
    if not modes or any(m not in MODES for m in modes):
        raise HdJadeError(f"--modes {args.modes!r}: choose from {', '.join(MODES)}")
    scenes = Path(__file__).resolve().parents[2] / "scenes"
    results = []
    for scene, width in (_parse_case(c) for c in args.case) if args.case else DEFAULT_CASES:
        path = Path(scene) if Path(scene).is_file() else scenes / scene
        try:
            results.append(run_startup_bench(args.baseline, path, width, args.repeats, modes))
        except FileNotFoundError as e:
            raise HdJadeError(str(e)) from e
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "startup.json").write_text(json.dumps(results, indent=1))
    return "\n\n".join(format_startup(r) for r in results)


def _parse_case(text: str) -> tuple[str, int]:
    from ..errors import HdJadeError
    scene, _, width = text.rpartition(":")
    if not scene or not width.isdigit() or int(width) < 1:
        raise HdJadeError(f"--case {text!r}: expected SCENE:WIDTH, e.g. lambert_sphere.usda:64")
    return scene, int(width)


register_bench("startup", "`hdjade record` process wall time against a baseline checkout "
               "(import and GL-context split, compiled and uncompiled modules)",
               _startup_args, _startup_report)


def _load_optional():
    for module in OPTIONAL_BENCH_MODULES:
        try:
            name, help_text, add_arguments, report = importlib.import_module(module).BENCH
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
            continue
        register_bench(name, help_text, add_arguments, report)


def _doc_args(p: argparse.ArgumentParser):
    g = p.add_argument_group("docs page")
    g.add_argument("--doc", type=Path, default=None, metavar="PAGE",
                   help="write the report into PAGE's <!-- bench:NAME --> block, beside "
                        "this command line (e.g. docs/benchmarks.md)")
    g.add_argument("--doc-block", default=None, metavar="NAME",
                   help="the block's name (default: the bench's name)")


def _run(name: str, report):
    """A bench's report (args → text) as a CLI command: print it, write its docs block."""
    def run(args) -> int:
        text = report(args)
        print(text)
        if args.doc is not None:
            from ..bench.doc_block import write_block
            argv = getattr(args, "argv", None) or sys.argv[1:]
            write_block(args.doc, args.doc_block or name, shlex.join(["hdjade", *argv]), text)
            print(f"→ {args.doc} (bench:{args.doc_block or name})")
        return 0
    return run


def register(subparsers):
    _load_optional()
    bench = subparsers.add_parser("bench", help="benchmarks (accuracy, speed, ...)")
    sub = bench.add_subparsers(dest="bench", required=True)
    for name, (help_text, add_arguments, report) in BENCHES.items():
        p = sub.add_parser(name, help=help_text)
        add_arguments(p)
        _doc_args(p)
        p.set_defaults(func=_run(name, report))
