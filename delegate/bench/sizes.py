"""``hdjade bench accuracy --sizes``: the seed's σ mappings against Mitsuba across object
sizes (the unit sphere at radius ``SIZES_MM``, back-lit and grazing, several materials).

A centimetre sphere's glow is far below relMSE's ε and its reference mostly noise, so the
sweep compares *profiles* of the back-lit pixels binned by our thickness AOV
(``PROFILE_BINS`` bins, floor ``PROFILE_FLOOR``). Metrics and results: docs/accuracy.md."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..reference import metrics as M
from ..reference.mitsuba_export import ExportOptions, export_scene
from ..reference.render import render_reference
from ..render.renderer import Renderer
from ..settings import RenderSettings
from . import methods as methods_mod
from . import scenes as S

SIZES_MM = (1.0, 3.0, 10.0, 20.0)          # sphere radius, mm
LIGHTS = ("back", "grazing")
MATERIALS = ("marble", "skin1", "wholemilk")
WIDTH = 40                                 # px
SPP = 256
PROFILE_BINS = 8                           # back-lit pixels grouped by our thickness d
PROFILE_FLOOR = 0.01                       # × the brightest bin: ln() floor for empty bins
# centimetre marble needs ~(σ_t d)² ≈ 10⁴ scattering events to cross: no truncation
REFERENCE_OPTIONS = ExportOptions(max_depth=65536, rr_depth=65536)


def size_methods() -> dict[str, dict]:
    """Every σ mapping (radiance texel), with and without the exit cosine, plus
    direct-only and the sketch literally."""
    methods = {"direct": {"translucency": False},
               "paper": {"attenuation": "paper", "refraction": "paper",
                         "cube_texel": "irradiance", "exit_cosine": False}}
    for mode, label in (("paper", "sigma_a"), ("sigma_t", "sigma_t"),
                        ("sigma_tr", "sigma_tr"), ("diffusion", "diffusion")):
        methods[f"{label},cos=off"] = {"attenuation": mode, "exit_cosine": False}
        methods[label] = {"attenuation": mode, "exit_cosine": True}
    return methods


def sized_sphere(radius_mm: float) -> S.SuiteScene:
    return dataclasses.replace(S.build_scene("sphere"), mm_per_unit=float(radius_mm))


def size_case(radius_mm: float, light_name: str, material: str):
    """(scene, light, snapshot) of one sweep case."""
    scene = sized_sphere(radius_mm)
    light = S.suite_light("sphere", light_name)
    return scene, light, S.suite_snapshot(scene, light, S.translucent_material(material))


def size_reference(snap, scene, width=WIDTH, spp=SPP, cache_dir=None, refresh=False,
                   allow_render=True):
    mscene = export_scene(snap, scene.camera, width, options=REFERENCE_OPTIONS)
    return render_reference(mscene, spp, cache_dir, refresh, allow_render)


def thickness_bins(d, mask, count=PROFILE_BINS):
    """Pixel groups of the back-lit ``mask`` by our thickness AOV (equal-count bins)."""
    edges = np.quantile(d[mask], np.linspace(0.0, 1.0, count + 1))
    idx = np.clip(np.searchsorted(edges, d, side="right") - 1, 0, count - 1)
    return [mask & (idx == b) for b in range(count)]


def bin_means(img, bins):
    return np.array([img[b].mean(axis=0) for b in bins])      # (bins, 3)


def backlit_metrics(img, trans, ref, half_a, half_b, mask, d) -> dict:
    """Profile error, mean ratio and k fit over the back-lit ``mask`` (module doc)."""
    bins = [b for b in thickness_bins(d, mask) if b.any()]
    ours, r, t = bin_means(img, bins), bin_means(ref, bins), bin_means(trans, bins)
    ha, hb = bin_means(half_a, bins), bin_means(half_b, bins)
    floor = PROFILE_FLOOR * max(float(r.max()), 1e-30)
    def profile_error(x):
        return float(np.mean(np.log((np.maximum(x, 0) + floor) / (r + floor)) ** 2))
    base = ours - t
    den = float((t * t / (r + floor) ** 2).sum())
    k = max(float((t * (r - base) / (r + floor) ** 2).sum() / den), 0.0) if den > 0 else None
    ratio = M.mean_ratio(img, ref, mask)
    return {"profile_error": profile_error(ours),
            "profile_noise": float(np.mean(np.log((ha + floor) / (hb + floor)) ** 2)) / 4.0,
            "profile_error_fit": profile_error(base + (k or 0.0) * t),
            "ratio": ratio, "log_ratio": float(np.mean(np.abs(np.log(np.maximum(ratio, 1e-30))))),
            "ratio_noise": float(np.mean(np.abs(np.log(np.array(M.mean_ratio(half_a, half_b,
                                                                            mask)))))) / 2.0,
            "k_backlit": k}


def evaluate_size(renderer_for, snap, scene, light, ref, methods) -> list[dict]:
    records = []
    for method, spec in methods.items():
        r = renderer_for(spec)
        frame = r.render(snap, scene.camera, aovs=("color", "normal", "direct", "thickness"))
        img = methods_mod.post_process(spec, frame, snap, r.settings)
        trans = img - frame["direct"][..., :3].astype(np.float64)
        masks = M.regions(frame["color"][..., 3], frame["normal"], light.to_light)
        rec = {"method": method, "settings": {"attenuation": r.settings.attenuation,
                                              "exit_cosine": r.settings.exit_cosine},
               "relmse": M.relmse(img, ref.image, masks["object"]),
               "relmse_backlit": M.relmse(img, ref.image, masks["backlit"])}
        rec.update(backlit_metrics(img, trans, ref.image, ref.half_a, ref.half_b,
                                   masks["backlit"], frame["thickness"][..., 0]))
        records.append(rec)
    return records


def run_size_sweep(out: Path, cache_dir=None, refresh=False, sizes=SIZES_MM, lights=LIGHTS,
                   materials=MATERIALS, width=WIDTH, spp=SPP, log=lambda message: None) -> list[dict]:
    from ..gl.context import create_context
    out.mkdir(parents=True, exist_ok=True)
    methods = size_methods()
    base = RenderSettings(width=width, pixel_samples=3)
    ctx = create_context()
    renderers = {}

    def renderer_for(spec):
        key = repr(sorted(spec.items()))
        if key not in renderers:
            renderers[key] = Renderer(methods_mod.method_settings(base, spec), ctx=ctx)
        return renderers[key]

    records = []
    try:
        for radius in sizes:
            for light_name in lights:
                for material in materials:
                    scene, light, snap = size_case(radius, light_name, material)
                    ref = size_reference(snap, scene, width, spp, cache_dir, refresh)
                    log(f"r={radius:g} mm {light_name} {material}: reference {ref.spp} spp "
                        f"({ref.render_s:.1f} s)")
                    for rec in evaluate_size(renderer_for, snap, scene, light, ref, methods):
                        rec.update(radius_mm=radius, light=light_name, material=material,
                                   reference_s=round(ref.render_s, 2), spp=ref.spp)
                        records.append(rec)
    finally:
        for r in renderers.values():
            r.close()
        ctx.release()
    from .accuracy import save_json
    save_json(records, out / "sizes.json")
    (out / "sizes.md").write_text(size_table(records))
    return records


def size_table(records) -> str:
    """Markdown: per radius and method, the back-lit profile error, |ln mean ratio| and
    median k (means over lights and materials)."""
    methods = list(dict.fromkeys(r["method"] for r in records))
    sizes = sorted({r["radius_mm"] for r in records})
    head = "| method | " + " | ".join(f"r = {s:g} mm" for s in sizes) + " | all |"
    lines = ["Back-lit region: profile error / |ln mean ratio| / median k_backlit", "",
             head, "|" + "---|" * (len(sizes) + 2)]
    for m in methods:
        cells = []
        for sel in [[s] for s in sizes] + [sizes]:
            sub = [r for r in records if r["method"] == m and r["radius_mm"] in sel]
            ks = [r["k_backlit"] for r in sub if r["k_backlit"] is not None]
            k = f"{np.median(ks):.2g}" if ks else "–"
            cells.append(f"{np.mean([r['profile_error'] for r in sub]):.3g} / "
                         f"{np.mean([r['log_ratio'] for r in sub]):.2f} / {k}")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", ("Object relMSE (ε = 0.01, the suite's metric; blind to a glow ≪ 0.1) "
                   "/ back-lit relMSE"), "", head, "|" + "---|" * (len(sizes) + 2)]
    for m in methods:
        cells = []
        for sel in [[s] for s in sizes] + [sizes]:
            sub = [r for r in records if r["method"] == m and r["radius_mm"] in sel]
            cells.append(f"{np.mean([r['relmse'] for r in sub]):.3g} / "
                         f"{np.mean([r['relmse_backlit'] for r in sub]):.3g}")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    noise = [r["profile_noise"] for r in records if r["method"] == methods[0]]
    rnoise = [r["ratio_noise"] for r in records if r["method"] == methods[0]]
    lines += ["", (f"reference noise (profile error between halves / 4): median "
                   f"{np.median(noise):.2g}, max {np.max(noise):.2g}; |ln mean ratio| "
                   f"noise median {np.median(rnoise):.2g}, max {np.max(rnoise):.2g}")]
    return "\n".join(lines) + "\n"
