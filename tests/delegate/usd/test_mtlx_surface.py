"""MaterialX surfaces in USD (``outputs:mtlx:surface``) → PreviewSurfaceData and
TranslucentData: standard_surface by MaterialX's own UsdPreviewSurface translation,
OpenPBR through its standard_surface names and its own defaults, ND_UsdPreviewSurface,
subsurface → σ, render-context order, unsupported nodes (one warning, preview fallback)."""

import logging

import numpy as np
import pytest
from pxr import Sdf, UsdGeom, UsdShade

from delegate.settings import RenderSettings
from delegate.shading.subsurface import medium_from_albedo
from delegate.usd.scene_delegate import UsdSceneDelegate

from .usd_helpers import (
    bind,
    jade_shader,
    mesh_of,
    mtlx_material,
    mtlx_node,
    quad,
    snapshot,
)

C3, F, V3 = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float, Sdf.ValueTypeNames.Vector3f


def bound(stage, material, path="/q"):
    bind(quad(stage, path).GetPrim(), material)
    return material


def test_standard_surface_constants_follow_the_materialx_translation(stage):
    bound(stage, mtlx_material(
        stage, "/Looks/m", base=(F, 0.5), base_color=(C3, (0.8, 0.4, 0.2)), metalness=(F, 0.25),
        specular_roughness=(F, 0.6), specular_IOR=(F, 1.4), opacity=(C3, (0.3, 0.6, 0.9)),
        emission=(F, 2.0), emission_color=(C3, (1.0, 0.5, 0.0)), coat=(F, 0.5),
        coat_color=(C3, (1.0, 1.0, 0.0))))
    snap = snapshot(stage, strict=True)
    s = snap.materials["/Looks/m"].surface
    atten = np.array([1.0, 1.0, 0.5])                     # mix(1, coat_color, coat)
    assert s.diffuse_color == pytest.approx(tuple(0.5 * np.array([0.8, 0.4, 0.2]) * atten))
    assert (s.metallic, s.roughness, s.ior, s.opacity) == pytest.approx((0.25, 0.6, 1.4, 0.6))
    assert s.emissive_color == pytest.approx(tuple(2.0 * np.array([1.0, 0.5, 0.0]) * atten))
    assert not s.use_specular_workflow and snap.warnings == ()


def test_unauthored_inputs_take_the_nodedef_defaults(stage):
    bound(stage, mtlx_material(stage, "/Looks/std"))
    bound(stage, mtlx_material(stage, "/Looks/pbr", "ND_open_pbr_surface_surfaceshader"), "/r")
    snap = snapshot(stage, strict=True)
    std, pbr = snap.materials["/Looks/std"].surface, snap.materials["/Looks/pbr"].surface
    assert std.diffuse_color == pytest.approx((0.8,) * 3)       # base 1 × base_color 0.8
    assert std.roughness == pytest.approx(0.2) and std.ior == pytest.approx(1.5)
    assert pbr.roughness == pytest.approx(0.3)                  # OpenPBR's own default
    assert snap.materials["/Looks/std"].translucent is None


def test_dielectric_specular_tint_uses_the_specular_workflow(stage):
    bound(stage, mtlx_material(stage, "/Looks/m", specular=(F, 0.5),
                               specular_color=(C3, (1.0, 0.5, 0.5)), specular_IOR=(F, 1.5)))
    s = snapshot(stage, strict=True).materials["/Looks/m"].surface
    assert s.use_specular_workflow
    assert s.specular_color == pytest.approx((0.02, 0.01, 0.01))   # tint × ((1.5−1)/(1.5+1))²


def test_transmission_fades_opacity(stage):
    bound(stage, mtlx_material(stage, "/Looks/glass", transmission=(F, 1.0)))
    s = snapshot(stage, strict=True).materials["/Looks/glass"].surface
    assert s.opacity == pytest.approx(0.25) and s.blended


def test_open_pbr_inputs_map_to_standard_surface_names(stage):
    bound(stage, mtlx_material(
        stage, "/Looks/m", "ND_open_pbr_surface_surfaceshader", base_weight=(F, 0.5),
        base_color=(C3, (0.2, 0.4, 0.6)), base_metalness=(F, 1.0), specular_roughness=(F, 0.1),
        geometry_opacity=(F, 0.5), emission_luminance=(F, 3.0)))
    s = snapshot(stage, strict=True).materials["/Looks/m"].surface
    assert s.diffuse_color == pytest.approx((0.1, 0.2, 0.3)) and s.metallic == 1.0
    assert s.roughness == pytest.approx(0.1) and s.opacity == pytest.approx(0.5)
    assert s.emissive_color == pytest.approx((3.0, 3.0, 3.0))


def test_usd_preview_surface_nodedef(stage):
    bound(stage, mtlx_material(stage, "/Looks/m", "ND_UsdPreviewSurface_surfaceshader",
                               diffuseColor=(C3, (0.1, 0.2, 0.3)), roughness=(F, 0.9),
                               useSpecularWorkflow=(Sdf.ValueTypeNames.Int, 1)))
    s = snapshot(stage, strict=True).materials["/Looks/m"].surface
    assert s.diffuse_color == pytest.approx((0.1, 0.2, 0.3)) and s.roughness == pytest.approx(0.9)
    assert s.use_specular_workflow and s.ior == pytest.approx(1.5)      # nodedef default


def test_standard_surface_subsurface_becomes_the_translucent_medium(stage):
    """σ from shading.subsurface: subsurface_color = multiple-scattering albedo, radius ×
    scale = mean free path in scene units (cm here: metersPerUnit 0.01 → 10 mm/unit)."""
    color, radius, scale = (0.9, 0.6, 0.3), (1.0, 0.5, 0.25), 0.2
    bound(stage, mtlx_material(stage, "/Looks/wax", subsurface=(F, 1.0),
                               subsurface_color=(C3, color), subsurface_radius=(C3, radius),
                               subsurface_scale=(F, scale), specular_IOR=(F, 1.4)))
    m = snapshot(stage, strict=True).materials["/Looks/wax"]
    t = m.translucent
    assert t is not None and t.mm_per_unit == pytest.approx(10.0) and t.ior == pytest.approx(1.4)
    sigma_t_per_mm = np.array(t.sigma_s) + np.array(t.sigma_a)
    assert sigma_t_per_mm == pytest.approx(1.0 / (np.array(radius) * scale * 10.0))
    s, a = medium_from_albedo(color, np.array(radius) * scale)
    assert t.sigma_s == pytest.approx(tuple(s / 10.0)) and t.sigma_a == pytest.approx(tuple(a / 10.0))
    assert m.surface.diffuse_color == pytest.approx(color) == t.diffuse_color  # mix(…, 1)


def test_open_pbr_subsurface_radius_scale_and_anisotropy(stage):
    bound(stage, mtlx_material(
        stage, "/Looks/skin", "ND_open_pbr_surface_surfaceshader", subsurface_weight=(F, 1.0),
        subsurface_color=(C3, (0.8, 0.5, 0.4)), subsurface_radius=(F, 0.5),
        subsurface_radius_scale=(C3, (1.0, 0.5, 0.25)), subsurface_scatter_anisotropy=(F, 0.5)))
    t = snapshot(stage, strict=True).materials["/Looks/skin"].translucent
    s, a = medium_from_albedo((0.8, 0.5, 0.4), 0.5 * np.array([1.0, 0.5, 0.25]), 0.5)
    assert t.sigma_s == pytest.approx(tuple(s / 10.0)) and t.sigma_a == pytest.approx(tuple(a / 10.0))


def test_render_context_order_jade_then_mtlx_then_universal(stage):
    """jade's JadeTranslucent beats a MaterialX subsurface; the MaterialX surface beats
    the universal UsdPreviewSurface."""
    m = mtlx_material(stage, "/Looks/m", subsurface=(F, 1.0), base_color=(C3, (0.1, 0.2, 0.3)),
                      universal={"diffuseColor": (C3, (0.9, 0.9, 0.9))})
    bound(stage, m)
    sss = snapshot(stage, strict=True).materials["/Looks/m"]
    assert sss.surface.diffuse_color == pytest.approx((1.0, 1.0, 1.0))   # subsurface_color 1
    assert sss.translucent.sigma_s != pytest.approx((1, 2, 3))
    jade = jade_shader(stage, "/Looks/m/Jade", sigmaS=(1, 2, 3))
    m.CreateSurfaceOutput("jade").ConnectToSource(jade.GetOutput("surface"))
    both = snapshot(stage, strict=True).materials["/Looks/m"]
    assert both.translucent.sigma_s == pytest.approx((1, 2, 3))
    assert both.surface == sss.surface


def test_unsupported_node_one_warning_then_the_preview_fallback(stage, caplog):
    noise = mtlx_node(stage, "/Looks/m/noise", "ND_noise3d_color3", C3)
    m = mtlx_material(stage, "/Looks/m", base_color=(C3, noise),
                      universal={"diffuseColor": (C3, (0.2, 0.7, 0.3))})
    bound(stage, m)
    bind(quad(stage, "/r", z=1).GetPrim(), m)
    delegate = UsdSceneDelegate(stage, RenderSettings())
    with caplog.at_level(logging.WARNING, "hdjade.usd"):
        snap = delegate.sync(0.0)[0]
        delegate.sync(1.0)
    delegate.close()
    assert snap.materials["/Looks/m"].surface.diffuse_color == pytest.approx((0.2, 0.7, 0.3))
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == 1 and "</Looks/m/noise> (ND_noise3d_color3)" in messages[0]
    assert "UsdPreviewSurface fallback" in messages[0]


def test_unsupported_node_without_fallback_keeps_the_rest_of_the_look(stage):
    noise = mtlx_node(stage, "/Looks/m/noise", "ND_noise3d_float", F)
    bound(stage, mtlx_material(stage, "/Looks/m", base_color=(C3, (0.1, 0.2, 0.3)),
                               specular_roughness=(F, noise)))
    snap = snapshot(stage)
    s = snap.materials["/Looks/m"].surface
    assert s.diffuse_color == pytest.approx((0.1, 0.2, 0.3)) and s.roughness == pytest.approx(0.5)
    assert len(snap.warnings) == 1 and "ND_noise3d_float" in snap.warnings[0]


def test_geompropvalue_display_color_drives_the_base_colour(stage):
    reader = mtlx_node(stage, "/Looks/m/cd", "ND_geompropvalue_color3", C3,
                       geomprop=(Sdf.ValueTypeNames.String, "displayColor"))
    bound(stage, mtlx_material(stage, "/Looks/m", base_color=(C3, reader)))
    UsdGeom.Mesh(stage.GetPrimAtPath("/q")).CreateDisplayColorAttr([(0.9, 0.1, 0.2)])
    snap = snapshot(stage, strict=True)
    assert snap.materials["/Looks/m"].surface.diffuse_from_display_color
    assert np.allclose(mesh_of(snap, "/q").colors, (0.9, 0.1, 0.2))


def test_nd_surface_on_the_universal_output_is_read(stage):
    material = UsdShade.Material.Define(stage, "/Looks/u")
    material.CreateSurfaceOutput().ConnectToSource(mtlx_node(
        stage, "/Looks/u/s", "ND_standard_surface_surfaceshader", base_color=(C3, (0, 0, 1))))
    bound(stage, material)
    s = snapshot(stage, strict=True).materials["/Looks/u"].surface
    assert s.diffuse_color == pytest.approx((0.0, 0.0, 1.0))        # base 1 × base_color
