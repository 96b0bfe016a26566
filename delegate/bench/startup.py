"""Start-up: the process wall time of ``hdjade record`` for one small frame, this checkout
against a baseline checkout (``git worktree add /tmp/old <commit>``), interleaved, split
into import, GL context and the rest, beside the floor no record can skip
(``FLOOR_PROBE``), with compiled and uncompiled modules (``hdjade bench startup``).

Ratios only: nothing here is asserted. Protocol and figures: docs/benchmarks.md."""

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
# what every `record` pays before any hdJade code runs (tests/delegate/cli/test_entry.py
# checks that a record imports all of it): argv[1] is the stage
FLOOR_PROBE = ("import os, sys, numpy, moderngl, OpenEXR\n"
               "from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade\n"
               "Usd.Stage.Open(sys.argv[1])\n"
               "moderngl.create_context(standalone=True, backend='egl')\n"
               "os._exit(0)")
MODES = ("bytecode", "source")
# (scene under scenes/, image width): a translucent sphere (the product's case) and a
# plain Lambert sphere
DEFAULT_CASES = (("marble_sphere.usda", 128), ("lambert_sphere.usda", 64))


def _env(checkout: Path, cache: Path, mode: str, pycache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), HDJADE_CACHE_DIR=str(cache))
    env.pop("PYTHONPYCACHEPREFIX", None)
    if mode == "bytecode":
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(pycache)
    else:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _record(checkout: Path, scene: Path, out: Path, size: int, env: dict,
            importtime: bool = False) -> tuple[float, float]:
    cmd = [sys.executable, *(["-X", "importtime"] if importtime else []), "-m", "delegate",
           "record", str(scene), str(out), "-w", str(size)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, check=False, cwd=checkout, env=env, capture_output=True, text=True,
                       timeout=300)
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


def _context(checkout: Path, env: dict) -> float:
    p = subprocess.run([sys.executable, "-c", _CONTEXT_PROBE], check=False, cwd=checkout,
                       env=env, capture_output=True, text=True, timeout=120)
    return float(p.stdout.strip().splitlines()[-1])


def _floor(scene: Path, env: dict) -> float:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", FLOOR_PROBE, str(scene)], check=False, env=env,
                       capture_output=True, text=True, timeout=120)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"start-up floor probe failed: {p.stderr.strip()[-400:]}")
    return wall


def _source_mode_note(checkout: Path) -> str | None:
    """``source`` mode means nothing cached: say so when the checkout holds bytecode."""
    if any(checkout.glob("delegate/**/__pycache__/*.pyc")):
        return f"{checkout} has __pycache__ bytecode: its 'source' rows use it"
    return None


def run_startup_bench(baseline: str | Path, scene: str | Path | None = None, size: int = 128,
                      repeats: int = 5, modes: tuple[str, ...] = ("bytecode",)) -> dict:
    """One case (scene, size), every mode, both checkouts interleaved; medians."""
    new = Path(__file__).resolve().parents[2]
    old = Path(baseline).resolve()
    if not (old / "delegate" / "__main__.py").is_file():
        raise FileNotFoundError(f"{old}: not an hdJade checkout (no delegate/__main__.py)")
    scene = Path(scene or new / "scenes" / "marble_sphere.usda").resolve()
    checkouts = {"this checkout": new, "baseline": old}
    result = {"scene": str(scene), "size": size, "repeats": repeats, "modes": {}, "notes": []}
    with tempfile.TemporaryDirectory(prefix="hdjade-startup-") as tmp:
        tmp = Path(tmp)
        for mode in modes:
            envs = {name: _env(path, tmp / f"cache-{i}", mode, tmp / f"pyc-{i}")
                    for i, (name, path) in enumerate(checkouts.items())}
            if mode == "source":
                result["notes"] += [n for n in map(_source_mode_note, checkouts.values()) if n]
            samples = _interleaved(checkouts, envs, scene, size, repeats, tmp)
            result["modes"][mode] = _rows(checkouts, samples)
    for mode, rows in result["modes"].items():
        result[f"ratio_{mode}"] = rows["ratio"]
    result["ratio"] = result["modes"][modes[0]]["ratio"]
    return result


def _interleaved(checkouts: dict, envs: dict, scene: Path, size: int, repeats: int,
                 tmp: Path) -> dict:
    out = {name: {"wall": [], "import": [], "context": []} for name in checkouts}
    out["floor"] = []
    for name, path in checkouts.items():                        # warm, untimed
        _record(path, scene, tmp / "warm.exr", size, envs[name])
    _floor(scene, envs["baseline"])
    for _ in range(repeats):
        out["floor"].append(_floor(scene, envs["baseline"]))
        for name, path in checkouts.items():
            target = tmp / f"{name[:4]}.exr"
            wall, _ = _record(path, scene, target, size, envs[name])
            _, imported = _record(path, scene, target, size, envs[name], importtime=True)
            out[name]["wall"].append(wall)
            out[name]["import"].append(imported)
            out[name]["context"].append(_context(path, envs[name]))
    return out


def _rows(checkouts: dict, samples: dict) -> dict:
    rows = {}
    floor = statistics.median(samples.pop("floor"))
    for name, v in samples.items():
        wall, imp, ctx = (statistics.median(v[k]) for k in ("wall", "import", "context"))
        rows[name] = {"checkout": str(checkouts[name]), "wall_s": round(wall, 3),
                      "import_s": round(imp, 3), "context_s": round(ctx, 3),
                      "rest_s": round(wall - imp - ctx, 3),
                      "wall_all_s": [round(w, 3) for w in v["wall"]]}
    base = rows["baseline"]["wall_s"]
    ratio = round(rows["this checkout"]["wall_s"] / base, 3)
    return {"rows": rows, "ratio": ratio, "floor_s": round(floor, 3),
            "floor_ratio": round(floor / base, 3)}


def format_startup(r: dict) -> str:
    lines = [(f"record of one {r['size']}-px-wide frame of {Path(r['scene']).name}: process "
              f"wall time, median of {r['repeats']} (interleaved)")]
    for mode, table in r["modes"].items():
        lines += ["", f"{mode}:", "", "| checkout | wall s | import s | GL context s | rest s |",
                  "|---|---|---|---|---|"]
        for name, row in table["rows"].items():
            lines.append(f"| {name} | {row['wall_s']:.3f} | {row['import_s']:.3f} | "
                         f"{row['context_s']:.3f} | {row['rest_s']:.3f} |")
        lines += ["", (f"ratio {table['ratio']:.2f} × baseline ({mode}); the floor (no hdJade "
                       f"code: interpreter, numpy, pxr, moderngl, OpenEXR, stage open, EGL "
                       f"context) {table['floor_s']:.3f} s = {table['floor_ratio']:.2f} × "
                       "baseline")]
    lines += [f"note: {n}" for n in r.get("notes", [])]
    return "\n".join(lines)
