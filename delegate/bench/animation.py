"""Animated-shot benchmarks (``hdjade bench speed`` part 2): what caching saves.

* camera-only shot of a static translucent asset: per-frame time of frames 2..N over
  the cold first frame (goal ≤ 0.5: shadows, cube and SH are reused);
* deforming shot (the bunny wobbles; time-sampled points) over the same shot static:
  what re-uploading points and re-running shadow + accumulation + SH costs per frame.
The Stanford dragon is never deformed (its terms forbid it); only the bunny deforms.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from pxr import Gf, UsdGeom

from ..geometry.camera_math import look_at
from ..settings import RenderSettings
from .speed import asset_stage


def _orbit(stage, frames: int, radius: float, height: float):
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/World/main_cam"))
    xf = UsdGeom.Xformable(cam.GetPrim())
    xf.ClearXformOpOrder()
    op = xf.AddTransformOp()
    for f in range(1, frames + 1):
        a = np.radians(3.0 * f)
        m = look_at([radius * np.sin(a), height, radius * np.cos(a)], [0, 0, 0], [0, 1, 0])
        op.Set(Gf.Matrix4d(m.T.tolist()), f)


def _wobble(stage, prim_path: str, frames: int, amplitude: float):
    attr = UsdGeom.Mesh(stage.GetPrimAtPath(prim_path)).GetPointsAttr()
    base = np.asarray(attr.Get(), dtype=np.float64)
    for f in range(1, frames + 1):
        phase = 2 * np.pi * f / frames
        offset = amplitude * np.sin(3.0 * base[:, 1:2] / np.ptp(base[:, 1]) * np.pi + phase)
        attr.Set((base + offset * [1.0, 0.0, 0.0]).astype(np.float32).tolist(), f)


def _shot(stage, settings, frames: int) -> list[float]:
    from ..api import StageRenderer
    walls = []
    with StageRenderer(stage, "/World/main_cam", settings) as r:
        for t in range(1, frames + 1):
            t0 = time.perf_counter()
            r.render(t)
            walls.append((time.perf_counter() - t0) * 1e3)
    return walls


def run_animation_bench(size: int = 512, frames: int = 10) -> dict:
    settings = RenderSettings(width=size, height=size, pixel_samples=1)
    stage, tris = asset_stage("dragon")
    cam_pos = np.array(UsdGeom.Xformable(stage.GetPrimAtPath("/World/main_cam"))
                       .ComputeLocalToWorldTransform(0).ExtractTranslation())
    _orbit(stage, frames, float(np.linalg.norm(cam_pos[[0, 2]])), float(cam_pos[1]))
    cam_walls = _shot(stage, settings, frames)
    static_stage, bunny_tris = asset_stage("bunny")
    deform_stage, _ = asset_stage("bunny")
    _wobble(deform_stage, "/World/bunny", frames, amplitude=0.15)
    static_walls = _shot(static_stage, settings, frames)
    deform_walls = _shot(deform_stage, settings, frames)
    def warm(w):
        return statistics.median(w[1:])
    return {
        "size": size, "frames": frames,
        "camera_only": {"asset": "dragon", "triangles": tris, "cold_ms": round(cam_walls[0], 2),
                        "per_frame_ms": round(warm(cam_walls), 2),
                        "ratio_vs_cold": round(warm(cam_walls) / cam_walls[0], 3)},
        "deforming": {"asset": "bunny", "triangles": bunny_tris,
                      "static_per_frame_ms": round(warm(static_walls), 2),
                      "deforming_per_frame_ms": round(warm(deform_walls), 2),
                      "ratio_vs_static": round(warm(deform_walls) / warm(static_walls), 3)},
    }


def format_animation(r: dict) -> str:
    c, d = r["camera_only"], r["deforming"]
    return "\n".join([
        f"animated shots, {r['size']}², {r['frames']} frames", "",
        "| shot | cold frame ms | frames 2..N ms | ratio |", "|---|---|---|---|",
        (f"| camera-only, {c['asset']} ({c['triangles']} tris) | {c['cold_ms']:.1f} | "
         f"{c['per_frame_ms']:.1f} | {c['ratio_vs_cold']:.2f} × cold |"),
        (f"| deforming {d['asset']} ({d['triangles']} tris) vs static | "
         f"{d['static_per_frame_ms']:.1f} (static) | {d['deforming_per_frame_ms']:.1f} | "
         f"{d['ratio_vs_static']:.2f} × static |")])
