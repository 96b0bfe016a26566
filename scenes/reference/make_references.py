"""Regenerate the small cached Mitsuba references the tests use (a minute or two on 2 cores),
or render the big figure references into the user cache.

    python scenes/reference/make_references.py [--prune] [--only NAME,...]
    python scenes/reference/make_references.py --figures [--spp 4096] [--cases bunny/back/skin1,...]
    python scenes/reference/make_references.py --looks [--cases sphere_back,dome_white,...]

Files are named by the reference cache key (``delegate.reference.render.cache_key``): any
change to a test scene or to the exporter changes the key, so stale files are never read;
``--prune`` deletes the files no test case names any more. ``--figures`` renders the
figure references (delegate/bench/figures.py, 256², ≥ 4096 spp: 10 min – 2 h each) into
scenes/reference/figure_refs in ``figures.REFERENCE_ORDER``, skipping those already there,
resuming one that was stopped (its ``.partial.exr``), and logs each one's time and noise
relMSE. ``--looks`` does the same for the look-dev suite (delegate/bench/looks.py, 256²,
each case's own spp, 512 unless it says otherwise) into scenes/reference/look_refs in
``looks.REFERENCE_ORDER``; cases the figure suite already holds are read from figure_refs.
Run it niced in the background: ``nohup nice -n 19 python … --looks > looks.log 2>&1 &``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))     # this checkout's delegate, imported below


def small_references(prune: bool, only: list[str] | None) -> int:
    from delegate.bench.reference_cases import REFERENCE_CASES, reference_for
    keep = set()
    for name in REFERENCE_CASES:
        if only and name not in only:
            ref, _ = reference_for(name, HERE, allow_render=False)
        else:
            ref, _ = reference_for(name, HERE, refresh=True)
            print(f"{name}: {ref.path.name} ({ref.spp} spp, {ref.render_s:.1f} s, "
                  f"noise relMSE {ref.noise_relmse:.1e})", flush=True)
        keep.add(ref.path.name)
    if prune:
        for f in HERE.glob("*.exr"):
            if f.name not in keep:
                f.unlink()
                print(f"pruned {f.name}")
    return 0


def figure_references(spp: int, cases: list[str] | None) -> int:
    from delegate.bench.figures import REFERENCE_ORDER, figure_reference
    order = [c for c in REFERENCE_ORDER
             if not cases or "/".join(c) in cases
             or (c[3] == "null" and "/".join(c[:3]) in cases)]
    for name, light, material, boundary in order:
        t0 = time.perf_counter()
        ref = figure_reference(name, light, material, spp, boundary)
        print(f"{name}/{light}/{material} boundary={boundary}: {ref.path} ({ref.spp} spp, "
              f"render {ref.render_s:.0f} s, wall {time.perf_counter() - t0:.0f} s, "
              f"noise relMSE {ref.noise_relmse:.2e})", flush=True)
    return 0


def look_references(cases: list[str] | None, spp: int | None) -> int:
    from delegate.bench.looks import LOOK_CASES, REFERENCE_ORDER, look_reference
    unknown = sorted(set(cases or ()) - set(LOOK_CASES))
    if unknown:
        print(f"unknown look case(s): {', '.join(unknown)} (known: {', '.join(LOOK_CASES)})",
              file=sys.stderr)
        return 1
    for name in [n for n in REFERENCE_ORDER if not cases or n in cases]:
        t0 = time.perf_counter()
        ref = look_reference(name, spp)
        print(f"{name}: {ref.path} ({ref.spp} spp, render {ref.render_s:.0f} s, wall "
              f"{time.perf_counter() - t0:.0f} s, noise relMSE {ref.noise_relmse:.2e})",
              flush=True)
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--prune", action="store_true")
    p.add_argument("--only", default=None, help="re-render only these small cases (comma list)")
    p.add_argument("--figures", action="store_true", help="the big figure references instead")
    p.add_argument("--looks", action="store_true", help="the look-dev suite's references")
    p.add_argument("--spp", type=int, default=None,
                   help="--figures: default 4096; --looks: default each case's own")
    p.add_argument("--cases", default=None, help="figure cases name/light/material[/boundary]; "
                   "--looks: case names")
    args = p.parse_args()
    cases = args.cases.split(",") if args.cases else None
    if args.looks:
        return look_references(cases, args.spp)
    if args.figures:
        return figure_references(args.spp or 4096, cases)
    return small_references(args.prune, args.only.split(",") if args.only else None)


if __name__ == "__main__":
    sys.exit(main())
