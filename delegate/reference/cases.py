"""The small named reference cases the tests compare against (cached in scenes/reference/).

``lambert_sphere``: a ρ=0.5 Lambert sphere under a distant light (exporter agreement);
``sphere_back_<material>``: the quick suite's back-lit sphere (seed vs direct-only);
``sphere_<r>mm_back_<material>``: the size sweep's sphere of radius r mm, back-lit
(bench/sizes.py: no path-length truncation).
"""

from __future__ import annotations

import numpy as np

from ..bench import scenes as S
from ..snapshot import MaterialData, PreviewSurfaceData
from .mitsuba_export import export_scene
from .render import render_reference

LAMBERT_ALBEDO = 0.5
LAMBERT_TO_LIGHT = np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0])
REFERENCE_CASES = {"lambert_sphere": (48, 64), "sphere_back_skin1": (64, 256),
                   "sphere_back_marble": (64, 256),
                   "sphere_20mm_back_marble": (32, 256)}   # name → (width, spp)


def case_snapshot(name: str):
    """(snapshot, camera, light) of a named case."""
    scene = S.build_scene("sphere")
    if name == "lambert_sphere":
        light = _towards(LAMBERT_TO_LIGHT)
        mat = MaterialData(S.MATERIAL_PATH, PreviewSurfaceData(
            diffuse_color=(LAMBERT_ALBEDO,) * 3, specular_color=(0, 0, 0),
            use_specular_workflow=True))
        return S.suite_snapshot(scene, light, mat), scene.camera, light
    if name.endswith("mm_back_" + name.rsplit("_", 1)[-1]):   # sphere_<r>mm_back_<mat>
        from ..bench.sizes import size_case
        radius = float(name.split("_")[1].removesuffix("mm"))
        scene, light, snap = size_case(radius, "back", name.rsplit("_", 1)[-1])
        return snap, scene.camera, light
    material = name.removeprefix("sphere_back_")
    light = S.suite_light("sphere", "back")
    return S.suite_snapshot(scene, light, S.translucent_material(material)), scene.camera, light


def reference_for(name: str, cache_dir, refresh: bool = False, allow_render: bool = True):
    width, spp = REFERENCE_CASES[name]
    snap, camera, _ = case_snapshot(name)
    from ..bench.sizes import REFERENCE_OPTIONS
    scene = export_scene(snap, camera, width, options=REFERENCE_OPTIONS if "mm_" in name else None)
    return render_reference(scene, spp, cache_dir, refresh, allow_render), scene


def _towards(to_light):
    from ..render.camera_math import look_at
    from ..snapshot import LightData, LightType
    m = look_at([0, 0, 0], -np.asarray(to_light), [0, 1, 0])
    return LightData("/light", LightType.DISTANT, m, (1, 1, 1), (0, 0, 0),
                     irradiance=(S.IRRADIANCE,) * 3)
