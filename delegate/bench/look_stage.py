"""Authoring pieces of the look-dev suite (``looks.py``): UsdLux lights placed as a lighting
artist places them, a grey Lambert floor and wall, a second translucent object.

Lights are placed by :func:`orbit` around the figure (azimuth from the view direction about
+Y, elevation above the horizon, distance in scene units) and aimed at the figure's centre:
the light's −Z (its emitting axis in UsdLux) points at it. Every local light has
``normalize`` on, as users often set. ``scale`` > 1 authors an ``xformOp:scale`` after the
aim (UsdLux: the transform's scale scales the light's shape).
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, UsdGeom, UsdLux, UsdShade

from ..geometry.camera_math import look_at

LAMBERT_GREY = 0.5                 # diffuseColor of the floor and the wall
FLOOR_SIZE = 40.0                  # scene units per side
WALL_HEIGHT = 20.0                 # scene units


def orbit(azimuth_deg: float, elevation_deg: float, distance: float, centre=(0, 0, 0)):
    """A position ``distance`` from ``centre``: ``azimuth_deg`` from +Z (the camera's side)
    towards +X, ``elevation_deg`` above the horizontal."""
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.asarray(centre, float) + distance * np.array(
        [np.cos(e) * np.sin(a), np.sin(e), np.cos(e) * np.cos(a)])


def aim(position, target=(0, 0, 0)) -> np.ndarray:
    """world_from_light of a light at ``position`` whose −Z points at ``target``."""
    return look_at(position, target, [0, 1, 0])


def _place(light, world_from_light, scale: float = 1.0):
    xf = UsdGeom.Xformable(light.GetPrim())
    xf.AddTransformOp().Set(Gf.Matrix4d(np.asarray(world_from_light).T.tolist()))
    if scale != 1.0:
        xf.AddScaleOp().Set(Gf.Vec3f(scale, scale, scale))
    return light


def _common(light, intensity: float, color=(1.0, 1.0, 1.0), normalize: bool = True):
    light.CreateIntensityAttr(float(intensity))
    light.CreateColorAttr(Gf.Vec3f(*color))
    light.CreateNormalizeAttr(bool(normalize))
    return light


def sphere_light(stage, path, position, radius, intensity, scale=1.0):
    light = _common(UsdLux.SphereLight.Define(stage, path), intensity)
    light.CreateRadiusAttr(float(radius))
    return _place(light, aim(position), scale)


def rect_light(stage, path, position, width, height, intensity, scale=1.0):
    light = _common(UsdLux.RectLight.Define(stage, path), intensity)
    light.CreateWidthAttr(float(width))
    light.CreateHeightAttr(float(height))
    return _place(light, aim(position), scale)


def disk_light(stage, path, position, radius, intensity, scale=1.0):
    light = _common(UsdLux.DiskLight.Define(stage, path), intensity)
    light.CreateRadiusAttr(float(radius))
    return _place(light, aim(position), scale)


def spot_light(stage, path, position, cone_deg, intensity, softness=0.0):
    """A point light (SphereLight, radius 0, treatAsPoint) with a ShapingAPI cone of
    half-angle ``cone_deg`` aimed at the figure."""
    light = _common(UsdLux.SphereLight.Define(stage, path), intensity)
    light.CreateRadiusAttr(0.0)
    light.CreateTreatAsPointAttr(True)
    shaping = UsdLux.ShapingAPI.Apply(light.GetPrim())
    shaping.CreateShapingConeAngleAttr(float(cone_deg))
    shaping.CreateShapingConeSoftnessAttr(float(softness))
    return _place(light, aim(position))


def dome_light(stage, path, intensity, texture: str | None = None, rotate_y_deg: float = 0.0):
    """A DomeLight of ``intensity`` (white), lat-long ``texture`` if given, turned about +Y
    by ``rotate_y_deg`` (how artists place an HDRI's sun)."""
    light = UsdLux.DomeLight.Define(stage, path)
    light.CreateIntensityAttr(float(intensity))
    if texture is not None:
        light.CreateTextureFileAttr(Sdf.AssetPath(str(texture)))
        light.CreateTextureFormatAttr(UsdLux.Tokens.latlong)
    if rotate_y_deg:
        UsdGeom.Xformable(light.GetPrim()).AddRotateYOp().Set(float(rotate_y_deg))
    return light


def lambert_material(stage, path, grey: float = LAMBERT_GREY):
    """A UsdPreviewSurface that is exactly Lambert: diffuseColor ``grey``, specular
    workflow with a black specularColor (no lobe in either renderer)."""
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    color = Sdf.ValueTypeNames.Color3f
    shader.CreateInput("diffuseColor", color).Set(Gf.Vec3f(grey, grey, grey))
    shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    shader.CreateInput("specularColor", color).Set(Gf.Vec3f(0.0, 0.0, 0.0))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(1.0)
    material.CreateSurfaceOutput().ConnectToSource(
        shader.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    return material


def _quad(stage, path, corners, material):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(*map(float, c)) for c in corners])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return mesh


def floor(stage, path, height: float, material, size: float = FLOOR_SIZE):
    """A ``size``×``size`` quad at y = ``height`` facing +Y, centred under the figure."""
    h = size / 2.0
    return _quad(stage, path, [(-h, height, h), (h, height, h), (h, height, -h),
                               (-h, height, -h)], material)


def wall(stage, path, z: float, bottom: float, material, width: float = FLOOR_SIZE,
         height: float = WALL_HEIGHT):
    """A ``width``×``height`` quad at z = ``z`` facing +Z (the camera), from y = ``bottom``."""
    h = width / 2.0
    return _quad(stage, path, [(-h, bottom, z), (h, bottom, z), (h, bottom + height, z),
                               (-h, bottom + height, z)], material)
