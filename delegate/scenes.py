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
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, UsdSkel

from .geometry.camera_math import look_at
from .usd.authoring import author_translucent_material
from .usd.mesh_import import _author_mesh as author_mesh

METERS_PER_UNIT = 0.01
SCENE_NAMES = ("lambert_sphere", "lambert_sphere_point", "marble_sphere", "jade_torus",
               "backlit_slab", "demo", "jade_bend", "marble_flyaround")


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
    distant_light(stage, "/World/back_light", [0.15, 0.45, -1.0], 8.0)  # strong rim/back key
    distant_light(stage, "/World/fill_light", [-0.4, 0.5, 1.0], 0.4)
    camera(stage, [0, 7.0, 30], [0, 2.0, 0], aperture_mm=(36.0, 20.25))
    stage.GetRootLayer().Save()


def write_all(folder: Path) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    builders = {"lambert_sphere": lambert_sphere,
                "lambert_sphere_point": lambda p: lambert_sphere(p, point_light=True),
                "marble_sphere": marble_sphere, "jade_torus": jade_torus,
                "backlit_slab": backlit_slab, "demo": demo,
                "jade_bend": jade_bend, "marble_flyaround": marble_flyaround}
    out = []
    for name in SCENE_NAMES:
        builders[name](folder / f"{name}.usda")
        out.append(folder / f"{name}.usda")
    return out


# --- animated shots --------------------------------------------------------------------
SHOT_FRAMES = (1, 24)            # time codes, 24 per second
BEND_JOINTS = ("base", "base/mid", "base/mid/tip")
BEND_JOINT_HEIGHTS = (-3.7, -1.2, 1.3)       # cm, along the capsule's axis (+Y)
BEND_BLEND_HALF_WIDTH = 1.0                  # cm: weights blend over ±this around a joint
BEND_MAX_DEG = 28.0                          # per bending joint, degrees


def _animated_stage(path: Path) -> Usd.Stage:
    stage = _new_stage(path)
    stage.SetStartTimeCode(SHOT_FRAMES[0])
    stage.SetEndTimeCode(SHOT_FRAMES[1])
    stage.SetTimeCodesPerSecond(24)
    return stage


def _frames():
    return range(SHOT_FRAMES[0], SHOT_FRAMES[1] + 1)


def _bend_weights(y: np.ndarray) -> np.ndarray:
    """(N,3) weights for (base, mid, tip): smoothsteps around the mid and tip joints."""
    def step(edge):
        x = np.clip((y - edge + BEND_BLEND_HALF_WIDTH) / (2 * BEND_BLEND_HALF_WIDTH), 0, 1)
        return x * x * (3 - 2 * x)
    past_mid, past_tip = step(BEND_JOINT_HEIGHTS[1]), step(BEND_JOINT_HEIGHTS[2])
    return np.c_[1 - past_mid, past_mid - past_tip, past_tip]


def _bend_skeleton(stage, path: str) -> UsdSkel.Skeleton:
    """Three joints up the Y axis; mid and tip sway about Z, ±BEND_MAX_DEG over the shot."""
    skel = UsdSkel.Skeleton.Define(stage, path)
    skel.CreateJointsAttr(list(BEND_JOINTS))
    heights = np.asarray(BEND_JOINT_HEIGHTS)
    local = np.diff(heights, prepend=0.0)                       # rest: parent → joint
    skel.CreateBindTransformsAttr([Gf.Matrix4d().SetTranslate((0, h, 0)) for h in heights])
    skel.CreateRestTransformsAttr([Gf.Matrix4d().SetTranslate((0, h, 0)) for h in local])
    anim = UsdSkel.Animation.Define(stage, f"{path}/Anim")
    anim.CreateJointsAttr(list(BEND_JOINTS))
    anim.CreateTranslationsAttr([Gf.Vec3f(0, float(h), 0) for h in local])
    anim.CreateScalesAttr([Gf.Vec3h(1, 1, 1)] * len(BEND_JOINTS))
    rotations = anim.CreateRotationsAttr()
    for t in _frames():
        phase = (t - SHOT_FRAMES[0]) / (SHOT_FRAMES[1] - SHOT_FRAMES[0])
        deg = BEND_MAX_DEG * np.sin(2 * np.pi * phase)
        bend = Gf.Quatf(Gf.Rotation(Gf.Vec3d(0, 0, 1), float(deg)).GetQuat())
        rotations.Set([Gf.Quatf(1), bend, bend], float(t))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    return skel


def jade_bend(path: Path):
    """Deforming translucent shot: a jade capsule (2,048 triangles) bending through UsdSkel
    (3 joints, linear blend skinning, frames 1–24), back-lit."""
    stage = _animated_stage(path)
    UsdSkel.Root.Define(stage, "/World/jade_bend")
    skel = _bend_skeleton(stage, "/World/jade_bend/Skel")
    capsule = trimesh.creation.capsule(height=5.0, radius=1.2, count=[32, 32])
    capsule.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    mesh = _mesh(stage, "/World/jade_bend/capsule", capsule)
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    weights = _bend_weights(np.asarray(capsule.vertices)[:, 1])
    binding.CreateJointIndicesPrimvar(False, 3).Set(np.tile([0, 1, 2], len(weights)).tolist())
    binding.CreateJointWeightsPrimvar(False, 3).Set(weights.ravel().tolist())
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    author_translucent_material(stage, "/World/Looks/jade", "jade",
                                bind_to=["/World/jade_bend/capsule"])
    distant_light(stage, "/World/back_light", [0.2, 0.4, -1.0], 3.0)
    distant_light(stage, "/World/fill_light", [-0.4, 0.5, 1.0], 0.3)
    camera(stage, [0, 0.5, 22], [0, 0, 0], aperture_mm=(36.0, 27.0))
    stage.GetRootLayer().Save()


def marble_flyaround(path: Path):
    """Camera fly-around of a static translucent object: a 2 cm marble sphere on an opaque
    floor, the main camera orbiting it once over frames 1–24; lights fixed."""
    stage = _animated_stage(path)
    floor = UsdGeom.Cube.Define(stage, "/World/floor")
    floor.CreateSizeAttr(1.0)
    floor_xf = np.diag([16.0, 0.2, 16.0, 1.0])
    floor_xf[1, 3] = -0.1  # top face at y = 0
    _set_matrix(floor.GetPrim(), floor_xf)
    _bind(stage, "/World/floor", preview_material(stage, "/World/Looks/floor", (0.35, 0.33, 0.3),
                                                  roughness=0.9))
    UsdGeom.Sphere.Define(stage, "/World/marble").CreateRadiusAttr(2.0)
    _set_matrix(stage.GetPrimAtPath("/World/marble"), _translate(0.0, 2.0, 0.0))
    author_translucent_material(stage, "/World/Looks/marble", "marble", bind_to=["/World/marble"])
    distant_light(stage, "/World/back_light", [0.3, 0.45, -1.0], 3.0)
    distant_light(stage, "/World/fill_light", [-0.4, 0.5, 1.0], 0.3)
    cam = camera(stage, [0, 5.0, 14], [0, 2.0, 0], aperture_mm=(36.0, 27.0))
    orbit = UsdGeom.Xformable(cam).GetOrderedXformOps()[0]
    orbit.GetAttr().Clear()
    frames = _frames()
    for t in frames:
        angle = 2 * np.pi * (t - SHOT_FRAMES[0]) / len(frames)      # one turn, no repeat
        eye = [14 * np.sin(angle), 5.0, 14 * np.cos(angle)]
        orbit.Set(Gf.Matrix4d(look_at(eye, [0, 2.0, 0], [0, 1, 0]).T.tolist()), float(t))
    stage.GetRootLayer().Save()

