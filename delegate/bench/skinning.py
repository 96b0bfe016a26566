"""``hdjade bench skinning``: what the kept topology plan saves when characters animate.

Reads frames 2..N of skinned shots through the scene delegate twice in one process,
interleaved frame by frame: *cached* (mesh.TopologyCache: only points and normals are
read and skinned) and *uncached* (the plan dropped before every frame: faces re-read,
re-validated, re-triangulated, primvars re-expanded — the behaviour before the cache).
Reports the median sync time of each and their ratio; no GL, only the USD read.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from ..settings import RenderSettings

SHOTS = ("usd-wg-assets/test_assets/USDZ/BrainStem/BrainStem.usdz",
         "usd-wg-assets/test_assets/USDZ/CesiumMan/CesiumMan.usdz")
REPO_SHOT = Path(__file__).resolve().parents[2] / "scenes" / "jade_bend.usda"


def _shots(root: Path) -> list[Path]:
    found = [root / s for s in SHOTS if (root / s).is_file()]
    return found + [REPO_SHOT]


def time_shot(path: Path, frames: int) -> dict:
    from pxr import Usd

    from ..usd.scene_delegate import UsdSceneDelegate
    stage = Usd.Stage.Open(str(path))
    start = stage.GetStartTimeCode()
    end = max(stage.GetEndTimeCode(), start + frames)
    times = [start + (end - start) * i / frames for i in range(frames + 1)]
    settings = RenderSettings(strict=False)
    # one stage each: USD's own caches must not favour whichever reads a frame second
    cached = UsdSceneDelegate(stage, settings)
    uncached = UsdSceneDelegate(Usd.Stage.Open(str(path)), settings)
    walls = {"cached": [], "uncached": []}
    try:
        for i, t in enumerate(times):
            order = (("cached", cached), ("uncached", uncached))
            for name, delegate in order[::1 if i % 2 else -1]:
                if name == "uncached":
                    for entry in delegate._table.entries.values():
                        entry.topology.invalidate()
                t0 = time.perf_counter()
                snap, _ = delegate.sync(t)
                walls[name].append((time.perf_counter() - t0) * 1e3)
    finally:
        cached.close()
        uncached.close()
    med = {k: statistics.median(v[1:]) for k, v in walls.items()}
    return {"shot": path.name, "meshes": len(snap.meshes),
            "triangles": sum(len(m.indices) for m in snap.meshes), "frames": frames,
            "cached_ms": round(med["cached"], 2), "uncached_ms": round(med["uncached"], 2),
            "ratio": round(med["cached"] / med["uncached"], 3)}


def run_skinning_bench(frames: int = 12, root: Path | None = None) -> list[dict]:
    from .gallery import default_assets_root
    return [time_shot(p, frames) for p in _shots(Path(root or default_assets_root()))]


def format_skinning(rows: list[dict]) -> str:
    out = ["| shot | meshes | triangles | sync ms, cached | sync ms, uncached | ratio |",
           "|---|---|---|---|---|---|"]
    out += [f"| {r['shot']} | {r['meshes']} | {r['triangles']} | {r['cached_ms']:.1f} | "
            f"{r['uncached_ms']:.1f} | {r['ratio']:.2f} |" for r in rows]
    return "\n".join(out)


def _args(p):
    p.add_argument("--frames", type=int, default=12, help="frames after the first")


def _run(args) -> str:
    return format_skinning(run_skinning_bench(args.frames))


# (name, help, add_arguments, run): registered by the bench CLI (delegate/cli/bench.py)
BENCH = ("skinning", "skinned shots: USD read per frame with and without the kept topology",
         _args, _run)
