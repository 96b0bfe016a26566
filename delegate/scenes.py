"""Procedural scenes the project ships in ``scenes/`` (written by ``scenes/generate.py``).

Every scene is authored through usd-core from code here, so the shipped ``.usda`` files
are reproducible: ``python scenes/generate.py`` rewrites them byte for byte.
Units: centimetres (``metersPerUnit = 0.01``), Y up, so the per-mm JadeTranslucent
coefficients become per-cm ×10 in the renderer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from .render.camera_math import look_at
from .shading.presets import author_translucent_material
from .usd.mesh_import import _author_mesh as author_mesh

METERS_PER_UNIT = 0.01
SCENE_NAMES = ("lambert_sphere", "lambert_sphere_point", "marble_sphere", "jade_torus",
               "backlit_slab", "demo")


def _new_stage(path: Path) -> Usd.Stage:
    path.unlink(missing_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, METERS_PER_UNIT)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    return stage


def _set_matrix(prim, world_from_local: np.ndarray):
    UsdGeom.Xformable(prim).AddTransformOp().Set(Gf.Matrix4d(np.asarray(world_from_local).T.tolist()))


def camera(stage, eye, target, focal_mm=50.0, aperture_mm=(36.0, 20.25), path="/World/main_cam"):
    """A perspective camera (USD lens values in mm = tenths of a cm scene unit)."""
    cam = UsdGeom.Camera.Define(stage, path)
    cam.CreateFocalLengthAttr(focal_mm)
    cam.CreateHorizontalApertureAttr(aperture_mm[0])
    cam.CreateVerticalApertureAttr(aperture_mm[1])
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.1, 1000.0))
    _set_matrix(cam.GetPrim(), look_at(eye, target, [0, 1, 0]))
    return cam


def distant_light(stage, path, to_light, irradiance, angle=0.53):
    """A normalized DistantLight: E = intensity (W/m²) arriving along −to_light."""
    light = UsdLux.DistantLight.Define(stage, path)
    light.CreateIntensityAttr(float(irradiance))
    light.CreateNormalizeAttr(True)
    light.CreateAngleAttr(float(angle))
    to_light = np.asarray(to_light, dtype=np.float64)
    _set_matrix(light.GetPrim(), look_at([0, 0, 0], -to_light / np.linalg.norm(to_light), [0, 1, 0]))
    return light


def preview_material(stage, path, color, roughness=0.6, specular=0.0):
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*color))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
    shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    shader.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(specular, specular, specular))
    material.CreateSurfaceOutput().ConnectToSource(shader.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    return material


def _bind(stage, prim_path, material):
    UsdShade.MaterialBindingAPI.Apply(stage.GetPrimAtPath(prim_path)).Bind(material)


def _mesh(stage, path, tm: trimesh.Trimesh, world_from_local=None):
    m = author_mesh(stage, path, tm)
    if world_from_local is not None:
        _set_matrix(m.GetPrim(), world_from_local)
    return m


def _translate(x, y, z, rot_x_deg=0.0):
    m = np.eye(4)
    c, s = np.cos(np.radians(rot_x_deg)), np.sin(np.radians(rot_x_deg))
    m[1:3, 1:3] = [[c, -s], [s, c]]
    m[:3, 3] = (x, y, z)
    return m


def torus(major=1.8, minor=0.7) -> trimesh.Trimesh:
    return trimesh.creation.torus(major_radius=major, minor_radius=minor,
                                  major_sections=64, minor_sections=32)


# --- the scenes ---------------------------------------------------------------------
def lambert_sphere(path: Path, point_light: bool = False):
    """Analytic check: a unit-albedo-0.5 sphere (r = 1), no material (displayColor →
    pure Lambert). Distant: E = 2 normalized; point: intensity 20 at 4 units."""
    stage = _new_stage(path)
    sphere = UsdGeom.Sphere.Define(stage, "/World/sphere")
    sphere.CreateRadiusAttr(1.0)
    sphere.CreateDisplayColorAttr([(0.5, 0.5, 0.5)])
    if point_light:
        light = UsdLux.SphereLight.Define(stage, "/World/point_light")
        light.CreateTreatAsPointAttr(True)
        light.CreateIntensityAttr(20.0)
        _set_matrix(light.GetPrim(), _translate(2.0, 2.0, 2.8))
    else:
        distant_light(stage, "/World/sun", [0.4, 0.5, 1.0], 2.0)
    camera(stage, [0, 0, 8], [0, 0, 0], focal_mm=50.0, aperture_mm=(20.0, 20.0))
    stage.GetRootLayer().Save()


def marble_sphere(path: Path):
    """A 2 cm marble sphere lit from behind (key) and softly from the front (fill)."""
    stage = _new_stage(path)
    UsdGeom.Sphere.Define(stage, "/World/sphere").CreateRadiusAttr(2.0)
    mat = author_translucent_material(stage, "/World/Looks/marble", "marble", bind_to=["/World/sphere"])
    distant_light(stage, "/World/back_light", [0.3, 0.4, -1.0], 3.0)
    distant_light(stage, "/World/fill_light", [-0.5, 0.3, 1.0], 0.3)
    camera(stage, [0, 0, 14], [0, 0, 0], aperture_mm=(36.0, 36.0))
    stage.GetRootLayer().Save()
    return mat


def jade_torus(path: Path):
    """Concave: a jade torus seen through its hole, back-lit (breaks the convex assumption)."""
    stage = _new_stage(path)
    _mesh(stage, "/World/torus", torus(), _translate(0, 0, 0, rot_x_deg=20.0))
    author_translucent_material(stage, "/World/Looks/jade", "jade", bind_to=["/World/torus"])
    distant_light(stage, "/World/back_light", [0.0, 0.35, -1.0], 3.0)
    distant_light(stage, "/World/fill_light", [0.4, 0.6, 1.0], 0.3)
    camera(stage, [0, 1.0, 12], [0, 0, 0], aperture_mm=(36.0, 27.0))
    stage.GetRootLayer().Save()


def backlit_slab(path: Path):
    """Thin part: a 4 mm skin slab with the light straight behind it."""
    stage = _new_stage(path)
    slab = trimesh.creation.box(extents=(4.0, 4.0, 0.4))
    _mesh(stage, "/World/slab", slab)
    author_translucent_material(stage, "/World/Looks/skin", "skin1", bind_to=["/World/slab"])
    distant_light(stage, "/World/back_light", [0.0, 0.0, -1.0], 3.0)
    distant_light(stage, "/World/fill_light", [0.3, 0.3, 1.0], 0.2)
    camera(stage, [1.5, 1.0, 10], [0, 0, 0], aperture_mm=(36.0, 27.0))
    stage.GetRootLayer().Save()


def demo(path: Path):
    """The README scene: marble sphere, jade torus and skin slab on an opaque floor, back-lit."""
    stage = _new_stage(path)
    floor = UsdGeom.Cube.Define(stage, "/World/floor")
    floor.CreateSizeAttr(1.0)
    floor_xf = np.diag([24.0, 0.2, 14.0, 1.0])
    floor_xf[1, 3] = -0.1  # top face at y = 0
    _set_matrix(floor.GetPrim(), floor_xf)
    _bind(stage, "/World/floor", preview_material(stage, "/World/Looks/floor", (0.35, 0.33, 0.3),
                                                  roughness=0.9))
    UsdGeom.Sphere.Define(stage, "/World/marble_sphere").CreateRadiusAttr(2.0)
    _set_matrix(stage.GetPrimAtPath("/World/marble_sphere"), _translate(-5.5, 2.0, 0.0))
    author_translucent_material(stage, "/World/Looks/marble", "marble", bind_to=["/World/marble_sphere"])
    _mesh(stage, "/World/jade_torus", torus(), _translate(0.0, 2.5, 0.0, rot_x_deg=-10.0))
    author_translucent_material(stage, "/World/Looks/jade", "jade", bind_to=["/World/jade_torus"])
    _mesh(stage, "/World/skin_slab", trimesh.creation.box(extents=(3.0, 4.0, 0.5)), _translate(5.5, 2.0, 0.0))
    author_translucent_material(stage, "/World/Looks/skin", "skin1", bind_to=["/World/skin_slab"])
    distant_light(stage, "/World/back_light", [0.15, 0.45, -1.0], 3.0)
    distant_light(stage, "/World/fill_light", [-0.4, 0.5, 1.0], 0.4)
    camera(stage, [0, 7.0, 30], [0, 2.0, 0], aperture_mm=(36.0, 20.25))
    stage.GetRootLayer().Save()


def write_all(folder: Path) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    builders = {"lambert_sphere": lambert_sphere,
                "lambert_sphere_point": lambda p: lambert_sphere(p, point_light=True),
                "marble_sphere": marble_sphere, "jade_torus": jade_torus,
                "backlit_slab": backlit_slab, "demo": demo}
    out = []
    for name in SCENE_NAMES:
        builders[name](folder / f"{name}.usda")
        out.append(folder / f"{name}.usda")
    return out
