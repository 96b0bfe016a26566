"""Authoring helpers: the recommended JadeTranslucent network, written as a user would."""

from __future__ import annotations

from ..shading.presets import resolve_preset
from .schema import JADE_RENDER_CONTEXT, JADE_TRANSLUCENT_ID


def author_translucent_material(stage, path: str, preset_or_values, *, roughness: float = 0.4,
                                bind_to=()):
    """Author the recommended network at ``path`` and return the ``UsdShade.Material``:
    a JadeTranslucent shader on ``outputs:jade:surface`` and a UsdPreviewSurface with the
    same diffuseColor on the universal ``outputs:surface``. ``bind_to``: prim paths to
    bind it to (MaterialBindingAPI applied)."""
    from pxr import Gf, Sdf, UsdShade

    preset = resolve_preset(preset_or_values)
    material = UsdShade.Material.Define(stage, path)
    jade = UsdShade.Shader.Define(stage, f"{path}/Translucent")
    jade.CreateIdAttr(JADE_TRANSLUCENT_ID)
    color = Sdf.ValueTypeNames.Color3f
    jade.CreateInput("sigmaS", color).Set(Gf.Vec3f(*preset.sigma_s))
    jade.CreateInput("sigmaA", color).Set(Gf.Vec3f(*preset.sigma_a))
    jade.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(preset.ior))
    jade.CreateInput("diffuseColor", color).Set(Gf.Vec3f(*preset.diffuse_color))
    jade_out = jade.CreateOutput("surface", Sdf.ValueTypeNames.Token)
    material.CreateSurfaceOutput(JADE_RENDER_CONTEXT).ConnectToSource(jade_out)
    preview = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    preview.CreateIdAttr("UsdPreviewSurface")
    preview.CreateInput("diffuseColor", color).Set(Gf.Vec3f(*preset.diffuse_color))
    preview.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    preview.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(preset.ior))
    material.CreateSurfaceOutput().ConnectToSource(
        preview.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    for prim_path in bind_to:
        prim = stage.GetPrimAtPath(prim_path)
        UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)
    return material
