"""The readers over the real usd-wg assets: nothing but typed errors escape the scene
delegate, and the asset-specific fixes (GeomSubset palettes, Teapot variants, authored
lights) hold with numbers."""

import time
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from delegate.api import StageRenderer
from delegate.bench.gallery import find_assets, render_asset
from delegate.errors import HdJadeError, StageOpenError
from delegate.settings import RenderSettings
from delegate.snapshot import LightType
from delegate.usd.scene_delegate import UsdSceneDelegate
from delegate.usd.stage import open_stage

from ...conftest import shared_asset

WG = "usd-wg-assets/"
SWEEP_MAX_BYTES = 4 << 20   # larger layers are skipped by the sweep (none today; see below)
# the only assets that may fail, and with which typed error (both are meant to fail to open)
EXPECTED_ERRORS = {
    "test_assets/foundation/stage_configuration/framesPerSecond/framesPerSecond_-1.usda":
        StageOpenError,
    "test_assets/foundation/stage_configuration/framesPerSecond/framesPerSecond_0.usda":
        StageOpenError,
}
VEHICLES = WG + "full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/"
TEAPOT = WG + "full_assets/Teapot/Teapot.usd"
SHADER_BALL = WG + "full_assets/StandardShaderBall/standard_shader_ball_scene.usda"
LIME_GREEN = (0.325, 0.825, 0.0)       # Teapot shadingVariant CeramicLimeGreen displayColor


def sync_once(stage, **settings):
    delegate = UsdSceneDelegate(stage, RenderSettings(**settings))
    try:
        return delegate.sync(Usd.TimeCode.Default())[0]
    finally:
        delegate.close()


def test_scene_delegate_raises_only_typed_errors_over_every_usd_wg_asset():
    """Open + one sync (no rendering) of every .usd/.usda/.usdc/.usdz: about 2 s for 179
    files on 2 cores. Files over SWEEP_MAX_BYTES would be skipped (shaderball.usda, the
    largest, is 3.2 MB and is read)."""
    root = shared_asset(WG)
    errors, skipped, t0 = {}, [], time.perf_counter()
    files = find_assets(root)
    for path in files:
        if path.stat().st_size > SWEEP_MAX_BYTES:
            skipped.append(path)
            continue
        try:
            sync_once(open_stage(str(path)))
        except HdJadeError as e:          # typed, one line naming the file or prim
            errors[str(path.relative_to(root))] = type(e)
    assert len(files) >= 170 and skipped == []
    assert errors == EXPECTED_ERRORS
    assert time.perf_counter() - t0 < 60.0


def test_vehicle_palette_textures_reach_each_geom_subset():
    path = shared_asset(VEHICLES + "tractor/asset/tractorBodyAsset.usda")
    snap = sync_once(open_stage(str(path)))
    body = {m.prim_path.rsplit("/", 1)[1]: m for m in snap.meshes
            if m.prim_path.startswith("/tractor/geo/tractor/")}
    assert sorted(body) == ["_1_backLightMax", "_2_redMax", "_3_greyMediumMax",
                            "_4_windowMax", "_5_frontLightMax", "_6_greyLightMax"]
    red = snap.material_of(body["_2_redMax"]).surface.texture("diffuseColor")
    assert Path(red.file).name == "red.jpg" and Path(red.file).is_file()
    assert body["_2_redMax"].uvs is not None


def test_vehicle_renders_in_its_palette_colours(ctx):
    """Before the GeomSubset fix every face drew the mesh's (unbound) grey: 0 red pixels."""
    frame, result = render_asset(shared_asset(VEHICLES + "sedan/asset/sedanFullAsset.usda"),
                                 64, ctx=ctx)
    rgb, covered = frame.aovs["color"][..., :3], frame.aovs["color"][..., 3] > 0.5
    # red.jpg ≈ (0.48, 0.04, 0.04) linear; the headlight's specular lobe desaturates it
    red = covered & (rgb[..., 0] > 2.0 * rgb[..., 1]) & (rgb[..., 0] > 2.0 * rgb[..., 2])
    assert result.error is None
    assert red.sum() / covered.sum() > 0.25, red.sum() / covered.sum()   # 0.34 measured


def test_teapot_default_variant_is_lime_green_display_color():
    """Teapot.usd selects modelVariant=Utah, shadingVariant=CeramicLimeGreen: a
    UsdPrimvarReader_float3 of displayColor, so lime green *is* the authored look."""
    snap = sync_once(open_stage(str(shared_asset(TEAPOT))))
    (mesh,) = snap.meshes
    assert snap.material_of(mesh).surface.diffuse_from_display_color
    assert np.allclose(mesh.colors, LIME_GREEN)


def test_fancy_teapot_samples_its_porcelain_texture(ctx):
    stage = open_stage(str(shared_asset(TEAPOT)))
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        stage.GetPrimAtPath("/Teapot").GetVariantSet("modelVariant").SetVariantSelection("Fancy")
    settings = RenderSettings(width=64, height=64, pixel_samples=1, shadow_map_size=256,
                              cube_face_size=16, strict=False)
    with StageRenderer(stage, settings=settings, ctx=ctx) as r:
        snap, _ = r.delegate.sync(Usd.TimeCode.Default().GetValue())
        frame = r.render(None)
    tex = snap.material_of(snap.meshes[0]).surface.texture("diffuseColor")
    assert Path(tex.file).name == "tea_set_01_diff_2k.jpg" and tex.uv_primvar == "st"
    rgba = frame.aovs["color"]
    mean = rgba[..., :3][rgba[..., 3] > 0.5].mean(axis=0)
    assert mean[1] < 1.3 * mean[0], mean                    # cream porcelain, not lime


def test_shader_ball_rect_lights_in_usdlux_units():
    """RectLight: radiance L = intensity (normalize off), J = L · width · height along -Z."""
    snap = sync_once(open_stage(str(shared_asset(SHADER_BALL))))
    lights = {light.prim_path.rsplit("/", 2)[-2] + "/" + light.prim_path.rsplit("/", 1)[1]: light
              for light in snap.lights}
    assert len(lights) == 5 and {light.light_type for light in lights.values()} == {LightType.RECT}
    left, top = lights["emitterLeft/light"], lights["emitterTop/light0"]
    assert left.radiance == pytest.approx((9.0,) * 3) and left.width == pytest.approx(14.96)
    assert left.intensity == pytest.approx((9.0 * 14.960001 ** 2,) * 3, rel=1e-6)
    assert top.intensity == pytest.approx((6.0 * 24.36 ** 2,) * 3, rel=1e-6)
    assert np.allclose(top.world_from_light[:3, 2], (0, 1, 0), atol=1e-6)   # emits down (-Y)
    assert np.allclose(left.world_from_light[:3, 2], (-1, 0, 0), atol=1e-6)
