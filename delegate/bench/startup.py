"""Start-up: the process wall time of ``hdjade record`` for one small frame, this checkout
against a baseline checkout (``git worktree add /tmp/old <commit>``), interleaved, with the
import and the GL-context creation split out:

* import: the sum over top-level modules of ``python -X importtime``'s cumulative time for
  the same command (everything the command imports, lazily imported modules included);
* context: a separate process timing ``create_context()`` of that checkout;
* the rest: wall − import − context (stage, first frame, EXR, exit).

Each checkout runs once untimed first (Mesa's shader cache and the proxy cache warm, as on
a farm node rendering its second frame).
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_IMPORT_LINE = re.compile(r"^import time:\s+\d+\s+\|\s+(\d+)\s+\|( *)(\S+)")
_CONTEXT_PROBE = ("import time; from delegate.gl.context import create_context; "
                  "t = time.perf_counter(); c = create_context(); "
                  "print(time.perf_counter() - t); c.release()")


def _env(checkout: Path, cache: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(checkout), HDJADE_CACHE_DIR=str(cache))


def _record(checkout: Path, scene: Path, out: Path, size: int, cache: Path,
            importtime: bool = False) -> tuple[float, float]:
    cmd = [sys.executable, *(["-X", "importtime"] if importtime else []), "-m", "delegate",
           "record", str(scene), str(out), "-w", str(size)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=checkout, env=_env(checkout, cache), capture_output=True,
                       text=True, timeout=300)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{checkout}: record failed: {p.stderr.strip()[-400:]}")
    imported = 0.0
    if importtime:
        for line in p.stderr.splitlines():
            m = _IMPORT_LINE.match(line)
            if m and len(m.group(2)) == 1:          # top level: one space after '|'
                imported += int(m.group(1)) / 1e6
    return wall, imported


def _context(checkout: Path, cache: Path) -> float:
    p = subprocess.run([sys.executable, "-c", _CONTEXT_PROBE], cwd=checkout,
                       env=_env(checkout, cache), capture_output=True, text=True, timeout=120)
    return float(p.stdout.strip().splitlines()[-1])


def run_startup_bench(baseline: str | Path, scene: str | Path | None = None, size: int = 128,
                      repeats: int = 5) -> dict:
    new = Path(__file__).resolve().parents[2]
    old = Path(baseline).resolve()
    scene = Path(scene or new / "scenes" / "marble_sphere.usda").resolve()
    checkouts = {"this checkout": new, "baseline": old}
    out = {name: {"wall": [], "import": [], "context": []} for name in checkouts}
    with tempfile.TemporaryDirectory(prefix="hdjade-startup-") as tmp:
        tmp = Path(tmp)
        caches = {name: tmp / f"cache-{i}" for i, name in enumerate(checkouts)}
        for name, path in checkouts.items():                    # warm, untimed
            _record(path, scene, tmp / "warm.exr", size, caches[name])
        for _ in range(repeats):
            for name, path in checkouts.items():
                wall, _ = _record(path, scene, tmp / f"{name[:4]}.exr", size, caches[name])
                _, imported = _record(path, scene, tmp / f"{name[:4]}.exr", size, caches[name],
                                      importtime=True)
                out[name]["wall"].append(wall)
                out[name]["import"].append(imported)
                out[name]["context"].append(_context(path, caches[name]))
    rows = {}
    for name, v in out.items():
        wall, imp, ctx = (statistics.median(v[k]) for k in ("wall", "import", "context"))
        rows[name] = {"checkout": str(checkouts[name]), "wall_s": round(wall, 3),
                      "import_s": round(imp, 3), "context_s": round(ctx, 3),
                      "rest_s": round(wall - imp - ctx, 3)}
    return {"scene": str(scene), "size": size, "repeats": repeats, "rows": rows,
            "ratio": round(rows["this checkout"]["wall_s"] / rows["baseline"]["wall_s"], 3)}


def format_startup(r: dict) -> str:
    lines = [f"record of one {r['size']}² frame of {Path(r['scene']).name}: process wall time, "
             f"median of {r['repeats']} (interleaved)",
             "| checkout | wall s | import s | GL context s | rest s |", "|---|---|---|---|---|"]
    for name, row in r["rows"].items():
        lines.append(f"| {name} | {row['wall_s']:.3f} | {row['import_s']:.3f} | "
                     f"{row['context_s']:.3f} | {row['rest_s']:.3f} |")
    lines.append(f"ratio {r['ratio']:.2f} × baseline")
    return "\n".join(lines)
