"""Material binding and surface resolution, JadeTranslucent included."""

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade

from delegate.usd.schema import jade_defaults

from .usd_helpers import bind, jade_shader, mesh_of, preview_material, quad, snapshot

C3, F = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float


def test_preview_surface_inputs(stage):
    mat = preview_material(stage, "/Looks/m", diffuseColor=(C3, (0.1, 0.2, 0.3)),
                           emissiveColor=(C3, (1, 1, 0)), specularColor=(C3, (0.5, 0.5, 0.5)),
                           useSpecularWorkflow=(Sdf.ValueTypeNames.Int, 1),
                           metallic=(F, 0.25), roughness=(F, 0.75), opacity=(F, 0.5), ior=(F, 1.4))
    bind(quad(stage, "/q").GetPrim(), mat)
    snap = snapshot(stage, strict=True)
    assert mesh_of(snap, "/q").material_path == "/Looks/m"
    s = snap.materials["/Looks/m"].surface
    assert s.diffuse_color == pytest.approx((0.1, 0.2, 0.3))
    assert s.emissive_color == (1, 1, 0) and s.specular_color == (0.5, 0.5, 0.5)
    assert s.use_specular_workflow and (s.metallic, s.roughness, s.opacity, s.ior) == \
        pytest.approx((0.25, 0.75, 0.5, 1.4))
    assert not s.diffuse_from_display_color and snap.materials["/Looks/m"].translucent is None


def test_unbound_mesh_and_unauthored_inputs(stage):
    quad(stage, "/q")
    bind(quad(stage, "/r", z=1).GetPrim(), preview_material(stage, "/Looks/plain"))
    snap = snapshot(stage, strict=True)
    assert mesh_of(snap, "/q").material_path is None
    assert snap.materials["/Looks/plain"].surface.diffuse_color == pytest.approx((0.18,) * 3)


def test_connection_to_interface_input_and_texture_fallback(stage):
    mat = preview_material(stage, "/Looks/m")
    shader = UsdShade.Shader(stage.GetPrimAtPath("/Looks/m/Preview"))
    iface = mat.CreateInput("tint", C3)
    iface.Set((0.9, 0.1, 0.1))
    shader.CreateInput("roughness", F).ConnectToSource(iface)  # type mismatch is fine for Get
    shader.CreateInput("diffuseColor", C3).ConnectToSource(iface)
    tex = UsdShade.Shader.Define(stage, "/Looks/m/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("fallback", Sdf.ValueTypeNames.Float4).Set((0.3, 0.3, 0.3, 1))
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set("missing.png")   # unresolved
    shader.CreateInput("emissiveColor", C3).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    bind(quad(stage, "/q").GetPrim(), mat)
    snap = snapshot(stage)
    s = snap.materials["/Looks/m"].surface
    assert s.diffuse_color == pytest.approx((0.9, 0.1, 0.1))
    assert s.emissive_color == pytest.approx((0.3, 0.3, 0.3))
    assert len(snap.warnings) == 1 and "emissiveColor" in snap.warnings[0]


def test_unfallbacked_texture_uses_display_color(stage):
    mat = preview_material(stage, "/Looks/m")
    tex = UsdShade.Shader.Define(stage, "/Looks/m/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    UsdShade.Shader(stage.GetPrimAtPath("/Looks/m/Preview")).CreateInput(
        "diffuseColor", C3).ConnectToSource(tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    bind(quad(stage, "/q").GetPrim(), mat)
    assert snapshot(stage).materials["/Looks/m"].surface.diffuse_from_display_color


def test_collection_binding(stage):
    mat = preview_material(stage, "/Looks/m", diffuseColor=(C3, (0, 1, 0)))
    root = UsdGeom.Xform.Define(stage, "/World").GetPrim()
    quad(stage, "/World/a")
    quad(stage, "/World/b")
    coll = Usd.CollectionAPI.Apply(root, "greens")
    coll.CreateIncludesRel().AddTarget("/World/b")
    UsdShade.MaterialBindingAPI.Apply(root).Bind(coll, mat, "greenBinding")
    snap = snapshot(stage, strict=True)
    assert mesh_of(snap, "/World/b").material_path == "/Looks/m"
    assert mesh_of(snap, "/World/a").material_path is None


def translucent_material(stage, path, context):
    mat = UsdShade.Material.Define(stage, path)
    jade = jade_shader(stage, f"{path}/Translucent", sigmaS=(1, 2, 3), ior=1.5)
    mat.CreateSurfaceOutput(context).ConnectToSource(jade.GetOutput("surface"))
    return mat


def test_jade_context_wins_over_universal(stage):
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    mat = translucent_material(stage, "/Looks/j", "jade")
    preview = UsdShade.Shader.Define(stage, "/Looks/j/Preview")
    preview.CreateIdAttr("UsdPreviewSurface")
    preview.CreateInput("diffuseColor", C3).Set((0.2, 0.7, 0.3))
    mat.CreateSurfaceOutput().ConnectToSource(preview.CreateOutput("surface", Sdf.ValueTypeNames.Token))
    bind(quad(stage, "/q").GetPrim(), mat)
    m = snapshot(stage, strict=True).materials["/Looks/j"]
    assert m.is_translucent
    t = m.translucent
    assert t.sigma_s == (1, 2, 3) and t.ior == 1.5 and t.mm_per_unit == pytest.approx(10.0)
    defaults = jade_defaults()
    assert t.sigma_a == pytest.approx(tuple(defaults["sigmaA"]))       # from Sdr, not constants
    assert t.diffuse_color == pytest.approx(tuple(defaults["diffuseColor"]))
    assert m.surface.diffuse_color == pytest.approx((0.2, 0.7, 0.3))   # universal fallback


def test_universal_jade_translucent_and_units(stage):
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    bind(quad(stage, "/q").GetPrim(), translucent_material(stage, "/Looks/u", ""))
    m = snapshot(stage, strict=True).materials["/Looks/u"]
    assert m.is_translucent and m.translucent.mm_per_unit == pytest.approx(1000.0)
    assert m.surface.diffuse_color == pytest.approx(m.translucent.diffuse_color)


def test_sdr_defaults_match_the_design():
    d = jade_defaults()
    assert tuple(d["sigmaS"]) == pytest.approx((2.19, 2.62, 3.00))
    assert tuple(d["sigmaA"]) == pytest.approx((0.0021, 0.0041, 0.0071))
    assert d["ior"] == pytest.approx(1.3) and tuple(d["diffuseColor"]) == pytest.approx((0.8,) * 3)


def test_sdr_node_source_asset_resolves():
    from pathlib import Path

    from pxr import Sdr

    from delegate.usd import register_jade_translucent
    assert register_jade_translucent()
    node = Sdr.Registry().GetShaderNodeByIdentifier("JadeTranslucent")
    assert node is not None and node.GetSourceType() == "glsl"
    assert Path(node.GetResolvedImplementationURI()).is_file()


