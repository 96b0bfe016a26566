"""The small named reference cases the tests compare against (cached in scenes/reference/).

``lambert_sphere``: a ρ=0.5 Lambert sphere under a distant light (exporter agreement);
``sphere_back_<material>``: the quick suite's back-lit sphere (seed vs direct-only);
``sphere_<r>mm_back_<material>``: the size sweep's sphere of radius r mm, back-lit
(bench/sizes.py: no path-length truncation);
``slab_<material>``: a semi-infinite slab (2 m × 2 m × 1 m, σ per mm: optically infinite)
lit 30° from its normal and seen 20° from it on the other side (the mean pixel colour is
the slab's BRDF for that geometry; ``slab_snapshot``);
``unit_sphere_<mpu>``: a skin1 sphere of radius 1 scene unit at metersPerUnit 0.001, 0.01
and 0.1 (2 mm, 2 cm, 20 cm across), front-lit 30° from the view (``unit_sphere_snapshot``).
The slab and unit-sphere cases are real USD stages authored as users write them (σ per mm,
ior 1.3, diffuseColor 0.8) and read back through the delegate.
"""

from __future__ import annotations

import numpy as np

from ..reference.mitsuba_export import export_scene
from ..reference.render import render_reference
from ..snapshot import MaterialData, PreviewSurfaceData
from . import scenes as S

LAMBERT_ALBEDO = 0.5
LAMBERT_TO_LIGHT = np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0])
SLAB_SIZE_M = (0.2, 0.1, 0.2)     # x, y (depth), z in metres; top face at y = 0
# millimetre units: Mitsuba offsets the rays it spawns by ~1e-4 scene units, which at
# σ_t ≈ 1500 per unit (metres) skips 15% of the first free path (measured: single
# scattering 11–15% low at metersPerUnit 1, 0.2% at 0.001)
SLAB_METERS_PER_UNIT = 0.001
SLAB_LIGHT_DEG = 30.0             # light direction from the top face's normal (+Y), towards +X
SLAB_VIEW_DEG = 20.0              # view direction from the normal, towards −X (other side)
SLAB_CAMERA_DISTANCE = 500.0      # scene units (mm) from the top face's centre
SLAB_TAN_HALF = 0.02              # tan of the half field: a ±10 mm footprint on the face
SLAB_MATERIALS = ("skin1", "marble", "ketchup")
UNIT_SPHERE_MPU = (0.001, 0.01, 0.1)
UNIT_SPHERE_MATERIAL = "skin1"
UNIT_SPHERE_LIGHT_DEG = 30.0      # degrees between light and view direction (front-lit)
UNIT_SPHERE_SUBDIVISIONS = 4
UNIT_SPHERE_CAMERA_DISTANCE = 6.0  # scene units
REFERENCE_CASES = {"lambert_sphere": (48, 64), "sphere_back_skin1": (64, 256),
                   "sphere_back_marble": (64, 256),
                   "sphere_20mm_back_marble": (32, 256),
                   "slab_skin1": (16, 256), "slab_marble": (16, 256),
                   "slab_ketchup": (16, 1024),
                   **{f"unit_sphere_{mpu:g}": (48, 256) for mpu in UNIT_SPHERE_MPU}}
# name → (width, spp)


def case_snapshot(name: str):
    """(snapshot, camera, light) of a named case."""
    if name.startswith("slab_"):
        return slab_snapshot(name.removeprefix("slab_"))
    if name.startswith("unit_sphere_"):
        return unit_sphere_snapshot(float(name.removeprefix("unit_sphere_")))
    scene = S.build_scene("sphere")
    if name == "lambert_sphere":
        light = _towards(LAMBERT_TO_LIGHT)
        mat = MaterialData(S.MATERIAL_PATH, PreviewSurfaceData(
            diffuse_color=(LAMBERT_ALBEDO,) * 3, specular_color=(0, 0, 0),
            use_specular_workflow=True))
        return S.suite_snapshot(scene, light, mat), scene.camera, light
    if name.endswith("mm_back_" + name.rsplit("_", 1)[-1]):   # sphere_<r>mm_back_<mat>
        from .sizes import size_case
        radius = float(name.split("_")[1].removesuffix("mm"))
        scene, light, snap = size_case(radius, "back", name.rsplit("_", 1)[-1])
        return snap, scene.camera, light
    material = name.removeprefix("sphere_back_")
    light = S.suite_light("sphere", "back")
    return S.suite_snapshot(scene, light, S.translucent_material(material)), scene.camera, light


def reference_for(name: str, cache_dir, refresh: bool = False, allow_render: bool = True):
    width, spp = REFERENCE_CASES[name]
    snap, camera, _ = case_snapshot(name)
    from .sizes import REFERENCE_OPTIONS
    scene = export_scene(snap, camera, width, options=REFERENCE_OPTIONS if "mm_" in name else None)
    return render_reference(scene, spp, cache_dir, refresh, allow_render), scene


def slab_snapshot(material: str):
    """(snapshot, camera, light) of the semi-infinite slab with a preset's σ (per mm)."""
    import trimesh
    size = np.asarray(SLAB_SIZE_M) / SLAB_METERS_PER_UNIT       # scene units
    box = trimesh.creation.box(size)
    box.apply_translation([0.0, -size[1] / 2, 0.0])
    box.unmerge_vertices()      # flat normals: the top face's normal is +Y everywhere
    return _user_snapshot(box, SLAB_METERS_PER_UNIT, material, _in_xy(SLAB_LIGHT_DEG),
                          SLAB_CAMERA_DISTANCE * _in_xy(-SLAB_VIEW_DEG), SLAB_TAN_HALF, "slab")


def unit_sphere_snapshot(meters_per_unit: float):
    """(snapshot, camera, light) of the radius-1 skin1 sphere at ``meters_per_unit``."""
    import trimesh

    from .figures import framing, to_light_at
    tm = trimesh.creation.icosphere(UNIT_SPHERE_SUBDIVISIONS, radius=1.0)
    eye, tan_half = framing(tm.vertices, UNIT_SPHERE_CAMERA_DISTANCE)
    return _user_snapshot(tm, meters_per_unit, UNIT_SPHERE_MATERIAL,
                          to_light_at(UNIT_SPHERE_LIGHT_DEG), eye, tan_half, "sphere")


def _user_snapshot(tm, meters_per_unit, material, to_light, eye, tan_half, prim_name):
    """Author the stage as a user would (bench/figures.py), read it back, delete it."""
    import tempfile
    from pathlib import Path

    from .figures import author_user_stage, read_user_stage
    with tempfile.TemporaryDirectory(prefix="hdjade_case_") as tmp:
        path = author_user_stage(Path(tmp) / f"{prim_name}.usda", tm, meters_per_unit,
                                 material, to_light, eye, tan_half, prim_name=prim_name)
        return read_user_stage(path)


def _in_xy(deg: float) -> np.ndarray:
    """Unit vector ``deg`` from +Y towards +X."""
    a = np.radians(deg)
    return np.array([np.sin(a), np.cos(a), 0.0])


def _towards(to_light):
    from ..geometry.camera_math import look_at
    from ..snapshot import LightData, LightType
    m = look_at([0, 0, 0], -np.asarray(to_light), [0, 1, 0])
    return LightData("/light", LightType.DISTANT, m, (1, 1, 1), (0, 0, 0),
                     irradiance=(S.IRRADIANCE,) * 3)
