"""``hdjade bench subsurface``: is a MaterialX subsurface look the medium it says it is?

Three measurements of the standard_surface → σ mapping on looks authored as USD: the
look against its JadeTranslucent twin (equal images), the albedo the inversion promises
(Mitsuba), and the look against a Mitsuba reference. References are small (``WIDTH``²,
``SPP`` spp) and cached like the suite's. Results: docs/accuracy.md."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from ..reference import metrics as M
from ..reference.mitsuba_export import ExportOptions, export_scene
from ..reference.render import render_reference
from ..shading.subsurface import medium_from_albedo
from ..snapshot import LightData, LightType, MaterialData
from . import scenes as S

WIDTH, SPP = 48, 256
ALBEDO_WIDTH, ALBEDO_SPP = 32, 256
ALBEDO_DISK_COS = 0.9        # the central disk: n·v above this (the normal faces the light)
FREE_PATHS_ACROSS = 20.0     # the albedo sphere's radius in (largest) mean free paths
# name → standard_surface (subsurface_color, subsurface_radius in mm, subsurface_scale)
LOOKS = {"skin": ((0.85, 0.55, 0.45), (1.0, 0.5, 0.25), 1.0),
         "wax": ((0.9, 0.8, 0.6), (4.0, 3.0, 2.0), 0.25)}
TIER_A = ExportOptions(max_depth=65536, rr_depth=65536)   # high albedo: long paths


def look_stage(name: str, mm_per_unit: float, twin: bool):
    """An in-memory stage with the look on ``/Looks/translucent``: a standard_surface
    (subsurface 1, specular_IOR 1 for tier A) or its JadeTranslucent twin."""
    from pxr import Sdf, Usd, UsdGeom, UsdShade
    color, radius_mm, scale = LOOKS[name]
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, mm_per_unit / 1000.0)
    material = UsdShade.Material.Define(stage, S.MATERIAL_PATH)
    radius = np.asarray(radius_mm) / mm_per_unit           # scene units, as MaterialX means
    C3, F = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float
    if not twin:
        node = UsdShade.Shader.Define(stage, f"{S.MATERIAL_PATH}/surface")
        node.CreateIdAttr("ND_standard_surface_surfaceshader")
        for key, kind, value in (("subsurface", F, 1.0), ("subsurface_color", C3, color),
                                 ("subsurface_radius", C3, tuple(radius)),
                                 ("subsurface_scale", F, scale), ("specular_IOR", F, 1.0)):
            node.CreateInput(key, kind).Set(value)
        material.CreateSurfaceOutput("mtlx").ConnectToSource(node.CreateOutput("out", C3))
        return stage
    sigma_s, sigma_a = medium_from_albedo(color, radius * scale)
    jade = UsdShade.Shader.Define(stage, f"{S.MATERIAL_PATH}/jade")
    jade.CreateIdAttr("JadeTranslucent")
    for key, value in (("sigmaS", sigma_s / mm_per_unit), ("sigmaA", sigma_a / mm_per_unit),
                       ("diffuseColor", color)):
        jade.CreateInput(key, C3).Set(tuple(float(v) for v in value))
    jade.CreateInput("ior", F).Set(1.0)
    material.CreateSurfaceOutput("jade").ConnectToSource(jade.CreateOutput("surface", C3))
    preview = UsdShade.Shader.Define(stage, f"{S.MATERIAL_PATH}/preview")
    preview.CreateIdAttr("UsdPreviewSurface")
    for key, kind, value in (("diffuseColor", C3, color), ("roughness", F, 0.2), ("ior", F, 1.0)):
        preview.CreateInput(key, kind).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(preview.CreateOutput("surface", C3))
    return stage


def look_material(name: str, mm_per_unit: float, twin: bool = False) -> MaterialData:
    """The MaterialData the scene delegate reads for the look (or its twin)."""
    from ..usd.diagnostics import Diagnostics
    from ..usd.material import read_material
    stage = look_stage(name, mm_per_unit, twin)
    return read_material(stage.GetPrimAtPath(S.MATERIAL_PATH), 0.0, mm_per_unit / 1000.0,
                         Diagnostics(strict=True))


def twin_difference(renderer, name: str, light_name: str = "back") -> dict:
    """Max |look − twin| over the image, and the look's σ (per mm)."""
    scene = S.build_scene("sphere")
    light = S.suite_light("sphere", light_name)
    images = []
    for twin in (False, True):
        material = look_material(name, scene.mm_per_unit, twin)
        snap = S.suite_snapshot(scene, light, material)
        images.append(renderer.render(snap, scene.camera, aovs=("color",))["color"])
        renderer.index.finalize(renderer.param)          # next material: fresh prims
    look = look_material(name, scene.mm_per_unit)
    return {"max_abs_difference": float(np.abs(images[0] - images[1]).max()),
            "peak": float(images[0][..., :3].max()),
            "sigma_s_per_mm": list(look.translucent.sigma_s),
            "sigma_a_per_mm": list(look.translucent.sigma_a)}


def albedo_case(name: str):
    """(snapshot, scene, light) of the semi-infinite albedo check."""
    from .sizes import sized_sphere
    radius_mm = FREE_PATHS_ACROSS * max(LOOKS[name][1]) * LOOKS[name][2]
    scene = sized_sphere(radius_mm)
    light = S.light_towards(0.0)
    material = look_material(name, scene.mm_per_unit)
    return S.suite_snapshot(scene, light, material), scene, light


def measured_albedo(renderer, name: str, cache_dir=None, refresh=False) -> dict:
    """Two readings of "the surface reflects A": at normal incidence (distant light from
    the camera: π·L/(E·cos θ) over the central disk) and under uniform light (a white
    ``constant`` dome of radiance 1: the mean radiance over the sphere's projected disk is
    the cosine-weighted, bi-hemispherical albedo)."""
    snap, scene, light = albedo_case(name)
    frame = renderer.render(snap, scene.camera, aovs=("color", "normal"))
    cos = frame["normal"] @ np.asarray(light.to_light)
    masks = M.regions(frame["color"][..., 3])
    disk = masks["interior"] & (cos > ALBEDO_DISK_COS)
    target = np.asarray(LOOKS[name][0])
    out = {"subsurface_color": list(target)}
    dome = LightData("/dome", LightType.DOME, np.eye(4), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    for key, lit, mask, scale in (
            ("normal", snap, disk, np.pi / (S.IRRADIANCE * cos[disk][:, None])),
            ("uniform", dataclasses.replace(snap, lights=(dome,)), masks["interior"], 1.0)):
        ref = render_reference(export_scene(lit, scene.camera, ALBEDO_WIDTH, options=TIER_A),
                               ALBEDO_SPP, cache_dir, refresh)
        value = (ref.image[mask] * scale).mean(axis=0)
        noise = np.abs((ref.half_a[mask] - ref.half_b[mask]) * scale).mean(axis=0) / 2
        out[key] = {"reflectance": value.tolist(), "ratio": (value / target).tolist(),
                    "noise": (noise / np.sqrt(mask.sum())).tolist(), "pixels": int(mask.sum()),
                    "reference_seconds": ref.render_s}
    return out


def reference_comparison(renderer, name: str, light_name: str, cache_dir=None,
                         refresh=False) -> dict:
    scene = S.build_scene("sphere")
    light = S.suite_light("sphere", light_name)
    snap = S.suite_snapshot(scene, light, look_material(name, scene.mm_per_unit))
    ref = render_reference(export_scene(snap, scene.camera, WIDTH, options=TIER_A), SPP,
                           cache_dir, refresh)
    frame = renderer.render(snap, scene.camera, aovs=("color", "normal"))
    img = frame["color"][..., :3].astype(np.float64)
    masks = M.regions(frame["color"][..., 3], frame["normal"], light.to_light)
    out = {"light": light_name, "noise_relmse": ref.noise_relmse,
           "relmse": M.relmse(img, ref.image, masks["object"])}
    for region in ("frontlit", "backlit"):
        if masks[region].any():
            out[f"ratio_{region}"] = M.mean_ratio(img, ref.image, masks[region])
    return out


def run_subsurface_bench(out: Path, cache_dir=None, refresh=False, looks=tuple(LOOKS),
                         log=print) -> dict:
    from ..gl.context import create_context
    from ..render.renderer import Renderer
    from ..settings import RenderSettings
    ctx = create_context()
    settings = RenderSettings(width=WIDTH, height=WIDTH, pixel_samples=2)
    results = {}
    try:
        for name in looks:
            with Renderer(settings, ctx=ctx) as r:
                rec = {"twin": twin_difference(r, name)}
            with Renderer(dataclasses.replace(settings, width=ALBEDO_WIDTH,
                                              height=ALBEDO_WIDTH), ctx=ctx) as r:
                rec["albedo"] = measured_albedo(r, name, cache_dir, refresh)
            with Renderer(settings, ctx=ctx) as r:
                rec["reference"] = [reference_comparison(r, name, light, cache_dir, refresh)
                                    for light in ("front", "back")]
            results[name] = rec
            log(f"{name}: {json.dumps(rec)}")
    finally:
        ctx.release()
    out.mkdir(parents=True, exist_ok=True)
    (out / "subsurface.json").write_text(json.dumps(results, indent=1))
    (out / "subsurface.md").write_text(subsurface_table(results))
    return results


def subsurface_table(results: dict) -> str:
    rows = [("| look | twin max abs diff | A (subsurface_color) | Mitsuba albedo ÷ A: "
             "normal incidence / uniform light | relMSE front / back (noise) | "
             "mean ratio front-lit / back-lit |"), "|---|---|---|---|---|---|"]
    def fmt(v):
        return "/".join(f"{x:.2f}" for x in v)
    for name, rec in results.items():
        front, back = rec["reference"]
        albedo = rec["albedo"]
        rows.append(f"| {name} | {rec['twin']['max_abs_difference']:.1e} | "
                    f"{fmt(albedo['subsurface_color'])} | {fmt(albedo['normal']['ratio'])} / "
                    f"{fmt(albedo['uniform']['ratio'])} | {front['relmse']:.3f} / "
                    f"{back['relmse']:.3f} ({front['noise_relmse']:.4f}) | "
                    f"{fmt(front.get('ratio_frontlit', []))} / "
                    f"{fmt(back.get('ratio_backlit', []))} |")
    return "\n".join(rows) + "\n"


def _bench_args(p):
    p.add_argument("--out", required=True, type=Path, help="output folder (json + md)")
    p.add_argument("--refresh-references", action="store_true", help="re-path-trace")


def _bench_run(args) -> str:
    run_subsurface_bench(args.out, refresh=args.refresh_references)
    return (args.out / "subsurface.md").read_text()


# (name, help, add_arguments, run): registered by the bench CLI (delegate/cli/bench.py)
BENCH = ("subsurface", "MaterialX subsurface → σ: twin, albedo and Mitsuba checks",
         _bench_args, _bench_run)
