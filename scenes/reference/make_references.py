"""Regenerate the small cached Mitsuba references the tests use (a few seconds on 2 cores).

    python scenes/reference/make_references.py [--prune]

Files are named by the reference cache key (``delegate.reference.render.cache_key``): any
change to a test scene or to the exporter changes the key, so stale files are never read;
``--prune`` deletes the files no test case names any more.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from delegate.reference.cases import REFERENCE_CASES, reference_for  # noqa: E402
from delegate.reference.render import cache_key  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--prune", action="store_true")
    args = p.parse_args()
    keep = set()
    for name in REFERENCE_CASES:
        ref, scene = reference_for(name, HERE, refresh=True)
        keep.add(ref.path.name)
        print(f"{name}: {ref.path.name} ({ref.spp} spp, {ref.render_s:.1f} s, "
              f"noise relMSE {ref.noise_relmse:.1e})")
    if args.prune:
        for f in HERE.glob("*.exr"):
            if f.name not in keep:
                f.unlink()
                print(f"pruned {f.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
