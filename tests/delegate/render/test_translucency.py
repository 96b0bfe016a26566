"""The SH-accumulation translucency pipeline end to end (USD → EXR-ready frame)."""

import numpy as np
import pytest

from delegate import scenes
from delegate.settings import RenderSettings

from .usd_scenes import add_opaque, add_sphere, add_translucent, new_stage, render

AOVS = ("color", "direct", "translucency", "thickness")


def backlit_sphere_stage(material="translucent", radius=1.0, **preset):
    stage = new_stage()
    add_sphere(stage, radius=radius)
    if material == "translucent":
        add_translucent(stage, "/World/sphere", **preset)
    else:
        add_opaque(stage, "/World/sphere")
    scenes.distant_light(stage, "/World/back", [0.0, 0.0, -1.0], 3.0)
    scenes.camera(stage, [0, 0, 8], [0, 0, 0], aperture_mm=(12.0, 12.0))
    return stage


def test_thickness_aov_is_diameter_at_centre_and_zero_on_lit_side(ctx):
    size = 512
    settings = RenderSettings(quality="final", width=33, shadow_map_size=size, pixel_samples=1)
    stage = backlit_sphere_stage()
    back = render(stage, settings, aovs=AOVS, ctx=ctx)
    # shadow texel: the distant light's orthographic tile spans the casters' bounding sphere
    texel = 2 * np.sqrt(3.0) / size
    d_centre = back["thickness"][16, 16, 0]
    assert abs(d_centre - 2.0) <= texel * (1 + settings.shadow_bias_texels)
    # seen from the light's side every visible point is where light enters: d = 0
    scenes.camera(stage, [0, 0, -8], [0, 0, 0], aperture_mm=(12.0, 12.0), path="/World/lit_cam")
    front = render(stage, settings, "/World/lit_cam", aovs=AOVS, ctx=ctx)
    covered = front["color"][..., 3] > 0.999
    assert covered.sum() > 200
    assert front["thickness"][covered].max() <= texel * 2


# A thin medium (σ per mm; ×10 per cm scene unit): light reaches the far side of a 2 cm
# sphere under every attenuation mode, so the test does not depend on the calibration.
THIN_MEDIUM = {"sigma_s": (0.1, 0.1, 0.1), "sigma_a": (0.01, 0.01, 0.01)}


def test_backlit_translucent_sphere_glows_where_opaque_is_dark(ctx):
    settings = RenderSettings(quality="final", width=32, shadow_map_size=256)
    jade = render(backlit_sphere_stage("translucent", **THIN_MEDIUM), settings, aovs=AOVS, ctx=ctx)
    opaque = render(backlit_sphere_stage("opaque"), settings, aovs=AOVS, ctx=ctx)
    centre = (slice(12, 20), slice(12, 20))
    assert np.all(jade["translucency"][centre] > 1e-3)
    assert jade["color"][centre][..., :3].mean() > 10 * max(opaque["color"][centre][..., :3].mean(), 1e-3)
    assert np.all(opaque["translucency"] == 0.0)
    # all colour AOVs are coverage-premultiplied, so beauty = direct + translucency exactly
    np.testing.assert_allclose(jade["color"][..., :3], jade["direct"] + jade["translucency"],
                               atol=1e-5)


@pytest.mark.parametrize("ior", [1.0, 1.5, 2.5])
@pytest.mark.parametrize("sigma", [0.0, 1e4])
def test_no_nan_or_inf_over_extreme_coefficients(ctx, ior, sigma):
    settings = RenderSettings(quality="final", width=16, shadow_map_size=128, cube_face_size=8)
    stage = backlit_sphere_stage(sigma_s=(sigma,) * 3, sigma_a=(sigma,) * 3, ior=ior)
    frame = render(stage, settings, aovs=AOVS, ctx=ctx)
    for name in AOVS:
        assert np.all(np.isfinite(frame[name])), name


@pytest.mark.parametrize("model,passes", [("tsm", ("tsm_capture",)),
                                          ("banterle", ("accumulate", "sh_project"))])
def test_stats_show_no_translucency_passes_without_translucent_prims(ctx, model, passes):
    settings = RenderSettings(quality="final", width=16, shadow_map_size=128, translucency_model=model)
    opaque = render(backlit_sphere_stage("opaque"), settings, ctx=ctx)
    for p in ("accumulate", "sh_project", "tsm_capture"):
        assert opaque.stats["passes"].get(p, 0) == 0
    assert opaque.stats["passes"]["shadow"] == 1 and opaque.stats["passes"]["forward"] == 1
    jade = render(backlit_sphere_stage("translucent"), settings, ctx=ctx)
    for p in ("accumulate", "sh_project", "tsm_capture"):   # only the model's own passes
        assert jade.stats["passes"].get(p, 0) == (1 if p in passes else 0), p


def test_each_translucent_prim_accumulates_once_and_offscreen_prims_are_skipped(ctx):
    stage = new_stage()
    add_sphere(stage, "/World/a", centre=(-1.5, 0, 0), subdivisions=3)
    add_sphere(stage, "/World/b", centre=(1.5, 0, 0), subdivisions=3)
    add_sphere(stage, "/World/offscreen", centre=(0, 40, 0), subdivisions=3)
    for p in ("/World/a", "/World/b", "/World/offscreen"):
        add_translucent(stage, p)
    scenes.distant_light(stage, "/World/back", [0, 0, -1], 3.0)
    scenes.camera(stage, [0, 0, 10], [0, 0, 0], aperture_mm=(20.0, 10.0))
    frame = render(stage, RenderSettings(quality="final", width=32, shadow_map_size=256,
                                         translucency_model="banterle"), ctx=ctx)
    assert frame.stats["passes"]["accumulate"] == 2
    assert frame.stats["passes"]["sh_project"] == 2
    # the tsm capture draws the prims in view once per light, all in one tile
    frame = render(stage, RenderSettings(quality="final", width=32, shadow_map_size=256), ctx=ctx)
    assert frame.stats["passes"]["tsm_capture"] == 1


def test_two_lights_each_contribute_translucency(ctx):
    settings = RenderSettings(quality="final", width=24, shadow_map_size=256)
    def one(*lights):
        stage = new_stage()
        add_sphere(stage, subdivisions=4)
        add_translucent(stage, "/World/sphere")
        for i, (d, e) in enumerate(lights):
            scenes.distant_light(stage, f"/World/l{i}", d, e)
        scenes.camera(stage, [0, 0, 8], [0, 0, 0], aperture_mm=(12.0, 12.0))
        return render(stage, settings, aovs=AOVS, ctx=ctx)["translucency"]
    a = one(([0.6, 0, -1], 2.0))
    b = one(([-0.6, 0, -1], 1.0))
    both = one(([0.6, 0, -1], 2.0), ([-0.6, 0, -1], 1.0))
    np.testing.assert_allclose(both, a + b, rtol=2e-3, atol=2e-4)


def test_shadowless_and_camera_lights_glow_as_a_shadowed_light_does(ctx):
    """Lights without shadows, for the lights the capture serves (distant and camera light):
    a DistantLight with ``shadow:enable = false`` gives the glow of the shadowed one (one
    convex prim: no other caster to shadow it), and a stage without lights lit by the
    camera light glows where the light leaves through thin parts."""
    from pxr import UsdLux
    settings = RenderSettings(quality="final", width=32, shadow_map_size=256)
    shadowed = render(backlit_sphere_stage("translucent", **THIN_MEDIUM), settings, aovs=AOVS,
                      ctx=ctx)
    stage = backlit_sphere_stage("translucent", **THIN_MEDIUM)
    UsdLux.ShadowAPI.Apply(stage.GetPrimAtPath("/World/back")).CreateShadowEnableAttr(False)
    shadowless = render(stage, settings, aovs=AOVS, ctx=ctx)
    a, b = shadowed["translucency"][..., :3].sum(), shadowless["translucency"][..., :3].sum()
    assert a > 0 and b == pytest.approx(a, rel=0.02)
    # the seed's term needs the shadow map's thickness: none without a shadow
    seed = render(stage, settings.replace(translucency_model="banterle"), aovs=AOVS, ctx=ctx)
    assert seed["translucency"].max() == 0.0
    # camera light (no light on the stage): the capture serves it too — the thin sphere
    # keeps only part of its surface reflectance (the rest leaves through the back), a
    # 100× denser medium of the same albedo keeps all of it
    def camera_lit(scale):
        medium = {k: tuple(x * scale for x in v) for k, v in THIN_MEDIUM.items()}
        st = backlit_sphere_stage("translucent", **medium)
        st.RemovePrim("/World/back")
        return render(st, settings, aovs=AOVS, ctx=ctx)["direct"][14:18, 14:18, :3].mean()
    thin, thick = camera_lit(1.0), camera_lit(100.0)
    assert 0 < thin < 0.8 * thick
