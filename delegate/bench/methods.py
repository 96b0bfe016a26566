"""The methods the accuracy suite compares: name → how to render it with our renderer.

A method is a settings override plus an optional post step computed from AOVs:
``direct`` (translucency off), ``thickness`` (direct + E/π·T(d) from the shadow-map
thickness AOV, no SH: the depth-map baseline), ``paper`` (the sketch read literally) and
the seed (current defaults) with one knob swept away from the defaults.
"""

from __future__ import annotations

import numpy as np

from ..settings import RenderSettings
from ..shading.attenuation import thickness_attenuation

SEED = {"translucency_model": "banterle"}     # the seed's SH pipeline (Banterle & Chalmers)


def quick_methods() -> dict[str, dict]:
    """``default`` is the shipped model (tsm); ``seed`` the seed's pipeline at its own
    defaults, and every knob of the seed swept from there."""
    seed_knobs = {
        "attenuation=sigma_t": {"attenuation": "sigma_t"},
        "attenuation=sigma_t,exit_cosine=off": {"attenuation": "sigma_t", "exit_cosine": False},
        "exit_cosine=off": {"exit_cosine": False},
        "peeled_thickness=on": {"peeled_thickness": True},
        "attenuation=sigma_tr": {"attenuation": "sigma_tr"},
        "cube_texel=irradiance": {"cube_texel": "irradiance"},
        "attenuation=paper": {"attenuation": "paper"},
        "cube_face_size=4": {"cube_face_size": 4},
        "cube_face_size=16": {"cube_face_size": 16},
        "sh_order=1": {"sh_order": 1},
        "shadow_map_size=256": {"shadow_map_size": 256},
    }
    return {
        "direct": {"translucency": False},
        "thickness": {"translucency": False, "_post": "thickness"},
        "paper": {**SEED, "attenuation": "paper", "refraction": "paper",
                  "cube_texel": "irradiance", "exit_cosine": False},
        "default": {},                              # quality=auto (the per-prim plan)
        "final": {"quality": "final"},              # the most accurate tier everywhere
        "draft": {"quality": "draft"},
        **{f"tier={t}": {"translucency_tier": t} for t in ("opaque", "transmission", "walk")},
        "tsm_size=128": {"tsm_size": 128},
        "tsm_size=512": {"tsm_size": 512},
        "seed": dict(SEED),
        **{f"seed,{k}": {**SEED, **v} for k, v in seed_knobs.items()},
    }


def full_methods() -> dict[str, dict]:
    m = quick_methods()
    for n in (8, 32, 128):
        m[f"seed,cube_face_size={n}"] = {**SEED, "cube_face_size": n}
    for s in (512, 2048):
        m[f"seed,shadow_map_size={s}"] = {**SEED, "shadow_map_size": s}
        m[f"shadow_map_size={s}"] = {"shadow_map_size": s}
    for r in ("off", "paper"):
        m[f"seed,refraction={r}"] = {**SEED, "refraction": r}
    m["shadow_pcf=0"] = {"shadow_pcf": 0}
    m["shadow_pcf=2"] = {"shadow_pcf": 2}
    m.update(proxy_methods())
    m.update(accumulation_point_methods())
    return m


def proxy_methods() -> dict[str, dict]:
    """The cube pass's decimated proxy: the full mesh (0 = never) vs a coarser proxy
    (the default 5000 already decimates the suite's 20480-triangle icosphere)."""
    return {f"seed,proxy_triangles={n}": {**SEED, "proxy_triangles": n} for n in (0, 1000)}


def accumulation_point_methods() -> dict[str, dict]:
    """Every accumulation point other than the default (settings.ACCUMULATION_POINTS)."""
    from ..settings import ACCUMULATION_POINTS
    default = RenderSettings().accumulation_point
    return {f"seed,accumulation_point={p}": {**SEED, "accumulation_point": p}
            for p in ACCUMULATION_POINTS if p != default}


def method_settings(base: RenderSettings, spec: dict) -> RenderSettings:
    return base.replace(**{k: v for k, v in spec.items() if not k.startswith("_")})


def post_process(spec: dict, frame, snapshot, settings: RenderSettings) -> np.ndarray:
    """The method's RGB image from the frame's AOVs."""
    rgb = frame["color"][..., :3].astype(np.float64)
    if spec.get("_post") != "thickness":
        return rgb
    mesh = snapshot.meshes[0]
    trans = snapshot.material_of(mesh).translucent
    light = snapshot.lights[0]
    d = frame["thickness"][..., 0].astype(np.float64)
    t = thickness_attenuation(d, trans.sigma_s_scene, trans.sigma_a_scene, settings.attenuation)
    e = np.asarray(light.irradiance, np.float64)
    covered = frame["color"][..., 3:4]
    return rgb + covered * np.where(d[..., None] > 0, t * e / np.pi, 0.0) \
        * settings.translucency_scale
