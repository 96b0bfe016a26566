"""``hdjade bench accuracy``: our renderer against Mitsuba references.

The suite (``run_suite``): every method of ``methods.py`` on every (scene, light,
material) case against one cached reference, per-region metrics and ``k_fit`` (the
translucency scale that fits best). ``--figures`` (``run_figures``): the scanned figures of
``figures.py`` through their authored USD stages. Protocol and results: docs/accuracy.md."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..reference import metrics as M
from ..reference.mitsuba_export import export_scene
from ..reference.render import render_reference
from ..render.renderer import Renderer
from ..settings import RenderSettings
from . import methods as methods_mod
from . import scenes as S
from .figure_report import write_figure_outputs
from .report import write_outputs


@dataclass(frozen=True)
class SuiteConfig:
    scenes: tuple[str, ...]
    lights: tuple[str, ...]
    materials: tuple[str, ...]
    width: int
    spp: int
    pixel_samples: int = 3
    methods: dict = field(default_factory=methods_mod.quick_methods)
    # asset scenes (Stanford bunny, dragon) run with their own lights × materials
    assets: tuple[str, ...] = ()
    asset_lights: tuple[str, ...] = ("front", "back")
    asset_materials: tuple[str, ...] = ("skin1", "marble")

    @classmethod
    def quick(cls):
        return cls(("sphere", "torus"), ("front", "back"), ("skin1", "marble"), 64, 256)

    @classmethod
    def full(cls):
        return cls(("sphere", "torus", "slab", "fin"), ("front", "grazing", "back"),
                   ("skin1", "marble", "wholemilk", S.LOW_ALBEDO), 64, 512,
                   methods=methods_mod.full_methods(), assets=S.available_assets())

    def cases(self):
        """(scene, light, material) of every case, assets last."""
        out = [(s, light, m) for s in self.scenes for light in self.lights
               for m in self.materials]
        return out + [(s, light, m) for s in self.assets for light in self.asset_lights
                      for m in self.asset_materials]


def run_suite(config: SuiteConfig, out: Path, cache_dir=None, refresh=False,
              allow_render=True, log=lambda message: None) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    base = RenderSettings(width=config.width, pixel_samples=config.pixel_samples)
    records, images = [], {}
    from ..gl.context import create_context
    ctx = create_context()
    try:
        scenes = {}
        for key in config.cases():
            scene_name, light_name, material_name = key
            if scene_name not in scenes:
                scenes[scene_name] = S.build_scene(scene_name)
            scene = scenes[scene_name]
            light = S.suite_light(scene_name, light_name)
            snap = S.suite_snapshot(scene, light, S.translucent_material(material_name))
            ref = render_reference(export_scene(snap, scene.camera, config.width),
                                   config.spp, cache_dir, refresh, allow_render)
            log(f"{'/'.join(key)}: reference {ref.spp} spp "
                f"({ref.render_s:.1f} s), noise relMSE {ref.noise_relmse:.2e}")
            for method, spec in config.methods.items():
                rec, img = evaluate(ctx, base, spec, snap, scene, light, ref)
                rec.update(scene=scene_name, light=light_name,
                           material=material_name, method=method)
                records.append(rec)
                images[key + (method,)] = img
            images[key + ("reference",)] = ref.image
    finally:
        ctx.release()
    write_outputs(records, images, out, config)
    return records


def evaluate(ctx, base, spec, snap, scene, light, ref):
    settings = methods_mod.method_settings(base, spec)
    with Renderer(settings, ctx=ctx, profile=True) as r:
        r.render(snap, scene.camera, aovs=("color",))      # warm-up: programs, buffers
        t0 = time.perf_counter()
        frame = r.render(_nudged(snap, light), scene.camera,
                         aovs=("color", "normal", "direct", "translucency", "thickness"))
        wall_ms = (time.perf_counter() - t0) * 1e3
    img = methods_mod.post_process(spec, frame, snap, settings)
    masks = M.regions(frame["color"][..., 3], frame["normal"], light.to_light)
    metrics = M.compare(img, ref.image, masks)
    noise = M.compare(ref.half_a, ref.half_b, masks, with_flip=True)
    trans = img - frame["direct"].astype(np.float64)  # both already coverage-weighted
    k, fit = fit_scale(img - trans, trans, ref.image, masks["object"])
    rec = {"settings": {k2: v for k2, v in asdict(settings).items()
                        if k2 in ("cube_face_size", "sh_order", "attenuation", "refraction",
                                  "shadow_map_size", "shadow_pcf", "translucency",
                                  "translucency_scale", "cube_texel", "exit_cosine",
                                  "peeled_thickness", "width",
                                  "accumulation_point", "proxy_triangles",
                                  "pixel_samples")},
           "ms_per_frame": round(wall_ms, 2), "gpu_ms": frame.stats.get("gpu_ms", {}),
           "regions": metrics,
           "noise_floor": {reg: {"relmse": v["relmse"] / 4.0, "flip": v["flip"]}
                           for reg, v in noise.items()},
           "k_fit": k, "relmse_fit": fit}
    rec["tiers"] = plan_tiers(frame.stats)
    obj = metrics.get("object", {})
    rec.update(relmse=obj.get("relmse"), flip=obj.get("flip"), bias=obj.get("bias"),
               relmse_backlit=metrics.get("backlit", {}).get("relmse"))
    return rec, img.astype(np.float32)


def plan_tiers(stats: dict) -> dict:
    """How many prims of a frame took each translucency tier (its stats' plans)."""
    from collections import Counter
    return dict(Counter(p["tier"] for p in stats.get("plans", {}).values()))


def fit_scale(base_img, trans, ref, mask):
    """argmin_k relMSE(base + k·trans, ref) over ``mask`` and the relMSE it reaches."""
    w = 1.0 / (ref[mask] ** 2 + M.RELMSE_EPSILON)
    t, resid = trans[mask], ref[mask] - base_img[mask]
    den = float((w * t * t).sum())
    if den <= 0.0:
        return None, M.relmse(base_img, ref, mask)
    k = float((w * t * resid).sum() / den)
    k = max(k, 0.0)
    return k, M.relmse(base_img + k * trans, ref, mask)


def _nudged(snap, light):
    """The same scene with the light turned by 1e-6 rad: a frame that redoes the shadow,
    accumulation and SH passes (they are cached for a static light)."""
    import dataclasses
    m = light.world_from_light.copy()
    c, s = np.cos(1e-6), np.sin(1e-6)
    m[:3, :3] = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ m[:3, :3]
    return dataclasses.replace(snap, lights=(dataclasses.replace(light, world_from_light=m),))


def save_json(records, path: Path):
    path.write_text(json.dumps(records, indent=1, default=float))


# --- figures mode (``--figures``): scanned figures at user sizes (bench/figures.py) ---------
FIGURE_PIXEL_SAMPLES = 2
# method → (settings overrides, the stage's colorSource or None)
FIGURE_METHODS = {
    "default": ({}, None),                          # quality=auto: the per-prim plan
    "final": ({"quality": "final"}, None),          # the most accurate tier everywhere
    "seed": (methods_mod.SEED, "diffuseColor"),   # as the seed shipped
    "seed+medium": (methods_mod.SEED, None),
    "direct": ({"translucency": False}, None),     # opaque surface, the medium's albedo
}
# the η = 1.3 bracket (``--boundary roughdielectric``): the refraction readings too
BRACKET_METHODS = {**FIGURE_METHODS,
                   **{f"seed,refraction={r}": ({**methods_mod.SEED, "refraction": r},
                                               "diffuseColor") for r in ("paper", "off")}}


def score_figure(ours, ref, coverage=None) -> dict:
    """The figure metrics of ``ours`` (H, W, 3) against a Reference (see run_figures);
    ``coverage`` (H, W) from our alpha adds ``relmse_object`` (the background, black in
    both, dilutes the whole-image relMSE by the object's share of the frame)."""
    raw = M.relmse(ours, ref.image)
    noise = ref.noise_relmse
    noise_binned = M.binned_relmse(ref.half_a, ref.half_b) / 4.0
    extra = {}
    if coverage is not None:
        obj = np.asarray(coverage) > 0.5
        extra = {"relmse_object": M.relmse(ours, ref.image, obj)
                 - M.relmse(ref.half_a, ref.half_b, obj) / 4.0, "object_pixels": int(obj.sum())}
    return {"relmse": raw - noise, "relmse_raw": raw, "noise_relmse": noise, **extra,
            "relmse_binned": M.binned_relmse(ours, ref.image) - noise_binned,
            "noise_relmse_binned": noise_binned,
            "flip": float(M.flip_map(ours, ref.image).mean()),
            "mean_ratio": M.mean_ratio(ours, ref.image)}


def method_overrides(base: RenderSettings, overrides: dict) -> RenderSettings:
    """``base.replace(**overrides)``; a setting this checkout lacks is a clear error."""
    from dataclasses import fields

    from ..errors import SettingsError
    missing = sorted(set(overrides) - {f.name for f in fields(RenderSettings)})
    if missing:
        raise SettingsError(f"render setting(s) {', '.join(missing)} do not exist in this "
                            f"checkout (delegate/settings.py): method needs them")
    return base.replace(**overrides)


def render_figure(ctx, case, settings, color_source, stage_dir=None):
    """(RGBA image, ms of the warm second frame with the light nudged, ms static, the
    plan's tiers) of the figure case's stage (written to ``stage_dir``) through
    ``api.StageRenderer``."""
    from ..api import StageRenderer
    from .figures import CAMERA_PATH, figure_case
    stage_path = figure_case(*case, color_source=color_source, cache_dir=stage_dir)[0]
    with StageRenderer(str(stage_path), CAMERA_PATH, settings, ctx=ctx) as r:
        r.render(aovs=("color",))                       # cold: programs, buffers
        _nudge_light(r.stage)
        t0 = time.perf_counter()
        frame = r.render(aovs=("color",))
        ms = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        r.render(aovs=("color",))
        ms_static = (time.perf_counter() - t0) * 1e3
    return frame["color"].astype(np.float64), ms, ms_static, plan_tiers(frame.stats)


def _nudge_light(stage, radians: float = 1e-6):
    """Turn the DistantLight by ``radians`` in the in-memory stage (not saved): the next
    frame redoes every light-dependent pass, as a frame with a moving light does."""
    from pxr import Gf, UsdGeom, UsdLux
    for prim in stage.Traverse():
        if prim.IsA(UsdLux.DistantLight):
            op = UsdGeom.Xformable(prim).GetOrderedXformOps()[0]
            op.Set(op.Get() * Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0),
                                                                  np.degrees(radians))))


def run_figures(out: Path, cases=None, spp: int = 4096, methods=None, cache_dir=None,
                allow_render=True, refresh=False, log=lambda message: None,
                boundary: str = "null") -> list[dict]:
    """Every figure case × method against its reference; writes results.json, report.md
    and one strip per case (ours | reference | error, per method) under ``out``."""
    from ..errors import SettingsError
    from ..gl.context import create_context
    from ..reference.render import MissingReference
    from .figures import IMAGE_SIZE, all_cases, figure_reference
    out.mkdir(parents=True, exist_ok=True)
    methods = methods or FIGURE_METHODS
    base = RenderSettings(width=IMAGE_SIZE, height=IMAGE_SIZE,
                          pixel_samples=FIGURE_PIXEL_SAMPLES)
    records, strips = [], {}
    ctx = create_context()
    try:
        for case in cases or all_cases():
            ref, options = None, tuple(spp) if isinstance(spp, (tuple, list)) else (spp,)
            for k, s in enumerate(options):     # the first cached (or, last, rendered) spp
                try:
                    ref = figure_reference(*case, spp=s, cache_dir=cache_dir, refresh=refresh,
                                           boundary=boundary,
                                           allow_render=allow_render and k == len(options) - 1,
                                           partial=not allow_render)
                    break
                except MissingReference as e:
                    missing = e
            if ref is None:
                log(f"{'/'.join(case)}: skipped, {missing}")
                continue
            log(f"{'/'.join(case)}: reference {ref.spp} spp, noise relMSE "
                f"{ref.noise_relmse:.2e}")
            images = {"reference": ref.image}
            for method, (overrides, color_source) in methods.items():
                rec = {"figure": case[0], "light": case[1], "material": case[2],
                       "method": method, "overrides": overrides, "color_source": color_source,
                       "reference_spp": ref.spp, "reference": str(ref.path),
                       "boundary": boundary}
                try:
                    settings = method_overrides(base, overrides)
                except SettingsError as e:         # a setting this checkout lacks
                    rec["error"] = str(e)
                    log(f"  {method}: {e}")
                    records.append(rec)
                    continue
                rgba, ms, ms_static, tiers = render_figure(ctx, case, settings,
                                                           color_source, out / "stages")
                img = rgba[..., :3]
                rec.update(score_figure(img, ref, rgba[..., 3]), ms_per_frame=round(ms, 2),
                           ms_static=round(ms_static, 2),
                           tiers=tiers)
                log(f"  {method}: relMSE {rec['relmse']:.4f} (binned {rec['relmse_binned']:.4f}, "
                    f"object {rec['relmse_object']:.4f}),"
                    f" FLIP {rec['flip']:.3f}, Σours/Σref "
                    + "/".join(f"{v:.2f}" for v in rec["mean_ratio"]) + f", {ms:.0f} ms")
                records.append(rec)
                images[method] = img
            strips[case] = images
    finally:
        ctx.release()
    write_figure_outputs(records, strips, out, spp)
    return records
