"""``hdjade bench speed``: what translucency costs over direct light, per pass.

All ratios come from runs in the same process on the same warm Renderer, so they hold
on any machine (absolute milliseconds only describe this one). Two regimes:

* ``moving light`` — the light turns 1° per frame, so every pass (shadow, accumulate,
  SH projection, forward) runs every frame: the seed's full per-frame cost.
* ``static`` — nothing changes after the first frame: shadow/cube/SH are cached and a
  frame is one forward pass (what a camera-only shot pays).
"""

from __future__ import annotations

import json
import logging
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..settings import RenderSettings
from ..snapshot import LightData, LightType

log = logging.getLogger(__name__)

ASSETS = {
    "dragon": "stanford_dragon_res3/dragon_vrip_res3.ply",
    "bunny": "stanford_bunny/bun_zipper.ply",
}


def shared_assets_dir() -> Path:
    return Path(__file__).resolve().parents[2].parent / "shared" / "assets"


def asset_mesh(asset: str, size_cm: float = 8.0):
    """The asset as a trimesh centred at the origin, its largest side ``size_cm``."""
    import trimesh
    path = shared_assets_dir() / ASSETS[asset]
    if not path.is_file():
        raise FileNotFoundError(f"{path}: benchmark asset not found (../shared/assets)")
    tm = trimesh.load(str(path), force="mesh", process=False)
    scale = size_cm / float(np.max(tm.extents))
    tm.apply_translation(-tm.bounds.mean(axis=0))
    tm.apply_scale(scale)
    return tm


def asset_stage(asset: str, preset: str = "marble", size_cm: float = 8.0):
    """An in-memory stage: the asset scaled to ``size_cm``, a translucent material, a
    distant back-light and a framing camera. The mesh is only read, never deformed."""
    from pxr import Usd, UsdGeom

    from .. import scenes
    from ..usd.authoring import author_translucent_material
    from ..usd.framing import framing_camera
    tm = asset_mesh(asset, size_cm)
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    UsdGeom.Xform.Define(stage, "/World")
    scenes._mesh(stage, f"/World/{asset}", tm)
    author_translucent_material(stage, "/World/Looks/m", preset, bind_to=[f"/World/{asset}"])
    scenes.distant_light(stage, "/World/back_light", [0.3, 0.4, -1.0], 3.0)
    cam = framing_camera(*tm.bounds, "Y", 1.0)
    scenes.camera(stage, cam.world_from_camera[:3, 3], [0, 0, 0], focal_mm=cam.focal_length * 10,
                  aperture_mm=(cam.horizontal_aperture * 10, cam.vertical_aperture * 10))
    return stage, len(tm.faces)


def _turned(light: LightData, degrees: float) -> LightData:
    a = np.radians(degrees)
    rot = np.eye(4)
    rot[[0, 0, 2, 2], [0, 2, 0, 2]] = np.cos(a), np.sin(a), -np.sin(a), np.cos(a)
    return replace(light, world_from_light=rot @ light.world_from_light)


def _frame_snapshot(snapshot, i: int, moving: bool):
    from dataclasses import replace as dc_replace
    if not moving:
        return snapshot
    lights = tuple(_turned(light, i + 1) if light.light_type == LightType.DISTANT else light
                   for light in snapshot.lights)
    return dc_replace(snapshot, lights=lights)


def _interleaved(renderers: dict, snapshot, camera, frames: int, moving: bool) -> dict:
    """Frame i of every mode runs back to back (ABCABC…), so load drift on a shared
    machine hits all modes alike; medians over frames. Wall times come from unprofiled
    renderers; the per-pass breakdown from a second, profiled round (profiling syncs the
    GPU after every pass, which would inflate the wall time of multi-pass modes)."""
    walls = _round(renderers, snapshot, camera, frames, moving)["walls"]
    for r in renderers.values():
        r.param.profile = True
    passes = _round(renderers, snapshot, camera, frames, moving)["passes"]
    for r in renderers.values():
        r.param.profile = False
    return {name: {"wall_ms": round(statistics.median(walls[name]), 2),
                   "gpu_ms": {k: round(statistics.median(v), 2) for k, v in passes[name].items()},
                   "passes_per_frame": {k: len(v) / frames for k, v in passes[name].items()}}
            for name in renderers}


def _round(renderers: dict, snapshot, camera, frames: int, moving: bool) -> dict:
    walls = {name: [] for name in renderers}
    passes = {name: {} for name in renderers}
    for r in renderers.values():
        r.render(_frame_snapshot(snapshot, -1, moving), camera)  # warm
    for i in range(frames):
        snap = _frame_snapshot(snapshot, i, moving)
        for name, r in renderers.items():
            t0 = time.perf_counter()
            frame = r.render(snap, camera)
            walls[name].append((time.perf_counter() - t0) * 1e3)
            for p, ms in frame.stats["gpu_ms"].items():
                passes[name].setdefault(p, []).append(ms)
    return {"walls": walls, "passes": passes}


def run_speed_bench(out_dir: str | Path | None = None, asset: str = "dragon", size: int = 512,
                    frames: int = 5, pixel_samples: int = 1) -> dict:
    from ..render.renderer import Renderer
    from ..usd.camera import find_camera
    from ..usd.scene_delegate import UsdSceneDelegate
    stage, triangles = asset_stage(asset)
    base = RenderSettings(width=size, height=size, pixel_samples=pixel_samples)
    variants = {
        "direct only": replace(base, translucency=False),
        "tsm (default)": base,
        "seed (banterle)": replace(base, translucency_model="banterle"),
        "seed, full-res cube pass": replace(base, translucency_model="banterle", proxy_triangles=0),
    }
    delegate = UsdSceneDelegate(stage, base, f"<{asset}>")
    snapshot, _ = delegate.sync(0.0)
    camera = find_camera(stage, "/World/main_cam", base, 0.0)
    results = {"asset": asset, "triangles": triangles, "size": size, "frames": frames,
               "pixel_samples": pixel_samples, "modes": {}}
    ctx_owner = Renderer(base)
    renderers = {name: Renderer(st, ctx=ctx_owner.ctx) for name, st in variants.items()}
    try:
        from ..gl.context import describe
        results["device"] = describe(ctx_owner.ctx)
        for regime, moving in (("moving light", True), ("static", False)):
            for name, r in _interleaved(renderers, snapshot, camera, frames, moving).items():
                results["modes"].setdefault(name, {})[regime] = r
    finally:
        for r in renderers.values():
            r.close()
        ctx_owner.close()
        delegate.close()
    d = results["modes"]["direct only"]
    seed = results["modes"]["seed (banterle)"]
    for name, m in results["modes"].items():
        for regime in ("moving light", "static"):
            m[regime]["ratio_vs_direct"] = round(m[regime]["wall_ms"] / d[regime]["wall_ms"], 3)
            m[regime]["ratio_vs_seed"] = round(m[regime]["wall_ms"] / seed[regime]["wall_ms"], 3)
    if out_dir:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / f"speed_{asset}.json").write_text(json.dumps(results, indent=1))
    return results


def format_speed(results: dict) -> str:
    lines = [(f"{results['asset']} ({results['triangles']} triangles), {results['size']}², "
              f"{results['pixel_samples']}² samples/pixel, {results['frames']} frames, "
              f"{results.get('device', '')}"), "",
             ("| mode | regime | ms/frame (wall) | × direct | × seed | shadow | tsm_capture | "
              "tsm_vertex_glow | tsm_glow_bounce | accumulate | sh_project | forward |"),
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in results["modes"].items():
        for regime, r in m.items():
            g = r["gpu_ms"]
            lines.append(f"| {name} | {regime} | {r['wall_ms']:.1f} | {r['ratio_vs_direct']:.2f} | "
                         f"{r.get('ratio_vs_seed', float('nan')):.2f} | "
                         + " | ".join(f"{g.get(p, 0.0):.1f}" for p in
                                      ("shadow", "tsm_capture", "tsm_vertex_glow",
                                       "tsm_glow_bounce", "accumulate", "sh_project",
                                       "forward")) + " |")
    return "\n".join(lines)
