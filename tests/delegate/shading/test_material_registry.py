"""The material registry (delegate/shading/materials.py): every entry's parts exist and
agree — its reader resolves in the USD layer and reads the data it names, its packing is
set on the forward program strictly (an undeclared name raises), its Mitsuba export is well formed, and a sphere of it
renders as the Lambert its inputs say (translucency off: the surface alone)."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
from pxr import Gf, Sdf, UsdLux, UsdShade

from delegate.shading.materials import (
    MATERIAL_MODELS,
    MEDIUM_UNIFORMS,
    export_material,
    material_uniforms,
    model_for_id,
)
from delegate.snapshot import PreviewSurfaceData, TranslucentData
from tests.delegate.reference import light_scenes as S

C3 = Sdf.ValueTypeNames.Color3f
F = Sdf.ValueTypeNames.Float


def _shader(stage, path, sdr_id, inputs, context=None):
    material = UsdShade.Material.Define(stage, "/World/Looks/M")
    shader = UsdShade.Shader.Define(stage, f"/World/Looks/M/{path}")
    shader.CreateIdAttr(sdr_id)
    for name, (kind, value) in inputs.items():
        shader.CreateInput(name, kind).Set(value)
    out = shader.CreateOutput("surface", Sdf.ValueTypeNames.Token)
    (material.CreateSurfaceOutput(context) if context else
     material.CreateSurfaceOutput()).ConnectToSource(out)
    return material


def _preview(stage, sdr_id):
    return _shader(stage, "S", sdr_id, {"diffuseColor": (C3, Gf.Vec3f(0.3, 0.5, 0.7)),
                                        "useSpecularWorkflow": (Sdf.ValueTypeNames.Int, 1),
                                        "specularColor": (C3, Gf.Vec3f(0, 0, 0))})


def _jade(stage, sdr_id):
    return _shader(stage, "S", sdr_id, {"diffuseColor": (C3, Gf.Vec3f(0.3, 0.5, 0.7)),
                                        "colorSource": (Sdf.ValueTypeNames.Token,
                                                        "diffuseColor")})


def _mtlx(stage, sdr_id):
    names = {"ND_open_pbr_surface_surfaceshader": ("base_color", "base_weight",
                                                   "specular_weight"),
             "ND_UsdPreviewSurface_surfaceshader": ("diffuseColor", None, None)}
    color, weight, spec = names.get(sdr_id, ("base_color", "base", "specular"))
    inputs = {color: (C3, Gf.Vec3f(0.3, 0.5, 0.7))}
    if weight:
        inputs.update({weight: (F, 1.0), spec: (F, 0.0)})
    else:
        inputs.update({"useSpecularWorkflow": (Sdf.ValueTypeNames.Int, 1),
                       "specularColor": (C3, Gf.Vec3f(0, 0, 0))})
    return _shader(stage, "S", sdr_id, inputs, context="mtlx")


AUTHORS = {"preview": _preview, "jade": _jade, "materialx": _mtlx}
ALBEDO = np.array([0.3, 0.5, 0.7])
CASES = [(m.name, sdr_id) for m in MATERIAL_MODELS for sdr_id in m.sdr_ids]


def test_every_model_has_a_reader_data_packer_and_example():
    assert set(AUTHORS) == {m.name for m in MATERIAL_MODELS}
    for model in MATERIAL_MODELS:
        module, name = model.reader.split(":")
        assert module.startswith("delegate.usd.")
        assert callable(getattr(importlib.import_module(module), name))
        assert model.gives in ("surface", "translucent", "look")
        if model.gives != "look":
            assert model.data is not None and callable(model.pack) and callable(model.mitsuba)
        for sdr_id in model.sdr_ids:
            assert model_for_id(sdr_id) is model


def _stage(name, sdr_id):
    stage = S.sphere_stage()
    ball = stage.GetPrimAtPath("/World/ball")
    UsdShade.MaterialBindingAPI(ball).UnbindAllBindings()
    material = AUTHORS[name](stage, sdr_id)
    UsdShade.MaterialBindingAPI(ball).Bind(material)
    sun = UsdLux.DistantLight.Define(stage, "/World/sun")
    sun.CreateIntensityAttr(2.0)
    sun.CreateNormalizeAttr(True)
    sun.CreateAngleAttr(0.0)                   # a delta light along −Z: E = 2 from +Z
    return stage


@pytest.mark.gl
@pytest.mark.parametrize("name,sdr_id", CASES)
def test_every_model_reads_packs_exports_and_renders(name, sdr_id, tmp_path):
    from delegate.api import render
    stage = _stage(name, sdr_id)
    snap, cam = S.read(stage, 32)
    (material,) = [m for m in snap.materials.values()]
    part = material.translucent if name == "jade" else material.surface
    assert isinstance(part, TranslucentData if name == "jade" else PreviewSurfaceData)
    packed = material_uniforms(material)
    assert packed["u_diffuse"] == pytest.approx(tuple(ALBEDO))
    if material.translucent is not None:
        assert set(MEDIUM_UNIFORMS) <= set(packed)
    exported = export_material(material, "null", "/World/ball")
    assert "bsdf" in exported and ("interior" in exported) == (material.translucent is not None)
    path = tmp_path / "m.usda"
    stage.GetRootLayer().Export(str(path))
    frame = render(str(path), camera="/World/cam", width=32, height=32, pixel_samples=1,
                   translucency=False)
    got = frame["color"][..., :3].astype(float)
    n, hit = S.sphere_normals(cam, 32, sub=1)
    inside = hit[..., 0] & (frame["color"][..., 3] > 0.999)
    expect = ALBEDO / math.pi * 2.0 * np.maximum(n[..., 0, 2:3], 0.0)
    ratio = got[inside].mean(axis=0) / expect[inside].mean(axis=0)
    np.testing.assert_allclose(ratio, 1.0, atol=0.03, err_msg=f"{name} {sdr_id}")
