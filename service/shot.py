"""A tiny animated translucent shot for the service's tests and benchmark.

A sphere (radius 1 cm, ``metersPerUnit`` 0.01) with a JadeTranslucent material (marble
coefficients, a UsdPreviewSurface fallback on the universal output) moving along x over
the frame range, lit by a UsdLux DistantLight from above left, seen by camera ``main_cam``.
"""

from __future__ import annotations

from pathlib import Path

MARBLE_SIGMA_S = (2.19, 2.62, 3.00)       # per mm (Jensen et al. 2001)
MARBLE_SIGMA_A = (0.0021, 0.0041, 0.0071)  # per mm


def write_shot(path: str | Path, frames: int = 8, travel: float = 0.5) -> Path:
    """Write the shot to ``path`` (frames 1..``frames``); returns the path."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(frames)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())

    sphere = UsdGeom.Sphere.Define(stage, "/World/ball")
    sphere.CreateRadiusAttr(1.0)
    move = sphere.AddTranslateOp()
    for f in range(1, frames + 1):
        x = travel * (2.0 * (f - 1) / max(frames - 1, 1) - 1.0)
        move.Set(Gf.Vec3d(x, 0.0, 0.0), f)

    material = UsdShade.Material.Define(stage, "/World/Looks/marble")
    jade = UsdShade.Shader.Define(stage, "/World/Looks/marble/Translucent")
    jade.CreateIdAttr("JadeTranslucent")
    jade.CreateInput("sigmaS", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*MARBLE_SIGMA_S))
    jade.CreateInput("sigmaA", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*MARBLE_SIGMA_A))
    jade.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(1.3)
    jade.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.8, 0.8, 0.8))
    material.CreateSurfaceOutput("jade").ConnectToSource(jade.ConnectableAPI(), "surface")
    preview = UsdShade.Shader.Define(stage, "/World/Looks/marble/Preview")
    preview.CreateIdAttr("UsdPreviewSurface")
    preview.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.8, 0.8, 0.8))
    material.CreateSurfaceOutput().ConnectToSource(preview.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(sphere.GetPrim()).Bind(material)

    light = UsdLux.DistantLight.Define(stage, "/World/key")
    light.CreateIntensityAttr(3.0)
    light.CreateNormalizeAttr(True)  # intensity is irradiance (3), not radiance of a 0.53° disc
    light.AddRotateXYZOp().Set(Gf.Vec3f(-35.0, 35.0, 0.0))  # from above, left of camera

    camera = UsdGeom.Camera.Define(stage, "/World/main_cam")
    camera.CreateFocalLengthAttr(50.0)
    camera.CreateHorizontalApertureAttr(24.0)
    camera.CreateVerticalApertureAttr(24.0)
    camera.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.0, 8.0))
    stage.GetRootLayer().Save()
    return path
