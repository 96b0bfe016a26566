"""DomeLight: drawn as the background through its lat-long image (OpenEXR
mapping, the dome's rotation applied), lighting every surface through its SH projection,
and crossing translucent prims through their mean chord (include/dome.glsl)."""

import numpy as np
import pytest
import trimesh
from pxr import Gf, UsdGeom, UsdLux

from delegate import scenes
from delegate.geometry.measure import mean_chord
from delegate.settings import RenderSettings
from delegate.shading import sh
from delegate.shading.dome import latlong_uv, project_latlong
from delegate.shading.medium import (
    medium_albedo,
    slab_reflectance_factor,
    slab_transmission_factor,
)
from tests.conftest import require_module

from .usd_scenes import add_opaque, add_sphere, add_translucent, new_stage, render

H, W = 32, 64


def _sky() -> np.ndarray:
    """A smooth lat-long image, periodic in u (rows top first)."""
    u = (np.arange(W) + 0.5) / W
    v = (np.arange(H) + 0.5) / H
    uu, vv = np.meshgrid(u, v)
    return np.stack([1.0 + 0.8 * np.cos(np.pi * vv), 1.0 + 0.5 * np.sin(2 * np.pi * uu),
                     0.6 + 0.4 * np.cos(2 * np.pi * uu) * np.sin(np.pi * vv)], -1)


def _sample(img, uv):
    """Bilinear lookup (wrapping in u, clamped in v) at texel centres, as the GPU does."""
    x = uv[..., 0] * W - 0.5
    y = np.clip(uv[..., 1] * H - 0.5, 0, H - 1)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    y1 = np.minimum(y0 + 1, H - 1)
    def c(yy, xx):
        return img[yy, xx % W]
    return (c(y0, x0) * (1 - fx) * (1 - fy) + c(y0, x0 + 1) * fx * (1 - fy)
            + c(y1, x0) * (1 - fx) * fy + c(y1, x0 + 1) * fx * fy)


def _stage(tmp_path, rotate_y=0.0, texture=True, radiance=1.0):
    oiio = require_module("OpenImageIO")
    stage = new_stage(meters_per_unit=1.0)
    add_sphere(stage, radius=1.0)
    dome = UsdLux.DomeLight.Define(stage, "/World/dome")
    dome.CreateIntensityAttr(radiance)
    if texture:
        path = str(tmp_path / "sky.exr")
        out = oiio.ImageOutput.create(path)
        out.open(path, oiio.ImageSpec(W, H, 3, oiio.FLOAT))
        out.write_image(_sky().astype(np.float32))
        out.close()
        dome.CreateTextureFileAttr(path)
    if rotate_y:
        UsdGeom.Xformable(dome).AddRotateYOp().Set(rotate_y)
    scenes.camera(stage, (0.0, 0.5, 5.0), (0.0, 0.0, 0.0), focal_mm=30.0, aperture_mm=(36.0, 36.0))
    return stage


def _view_directions(frame, shape):
    m = np.linalg.inv(frame.metadata["worldToNDC"])
    h, w = shape
    x = ((np.arange(w) + 0.5) / w) * 2 - 1
    y = 1 - ((np.arange(h) + 0.5) / h) * 2
    xx, yy = np.meshgrid(x, y)
    pts = [np.stack([xx, yy, np.full_like(xx, z), np.ones_like(xx)], -1) @ m.T for z in (-1, 1)]
    d = pts[1][..., :3] / pts[1][..., 3:] - pts[0][..., :3] / pts[0][..., 3:]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize("rotate_y", [0.0, 90.0])
def test_background_is_the_dome_along_each_view_ray(ctx, tmp_path, rotate_y):
    stage = _stage(tmp_path, rotate_y)
    frame = render(stage, RenderSettings(width=48, pixel_samples=1), ctx=ctx,
                   aovs=("color", "primId"))
    color, prim = frame["color"], frame["primId"][..., 0]
    d = _view_directions(frame, color.shape[:2])
    a = np.radians(rotate_y)
    world_from_dome = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    expect = _sample(_sky(), latlong_uv(d @ world_from_dome))   # dome_from_world · d
    empty = prim < 0
    assert empty.sum() > 0.5 * empty.size
    assert np.allclose(color[empty][:, :3], expect[empty], rtol=0.01, atol=0.01)
    assert np.all(color[empty][:, 3] == 1.0)
    off = render(stage, RenderSettings(width=48, pixel_samples=1, dome_background=False), ctx=ctx)
    assert np.all(off["color"][empty] == 0.0)


def test_a_lambert_sphere_reads_the_domes_sh_irradiance(ctx, tmp_path):
    stage = _stage(tmp_path, 30.0)
    add_opaque(stage, "/World/sphere", (0.8, 0.8, 0.8))
    frame = render(stage, RenderSettings(width=48, pixel_samples=1), ctx=ctx,
                   aovs=("color", "normal", "primId"))
    a = np.radians(30.0)
    world_from_dome = np.eye(4)
    world_from_dome[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    coeffs = project_latlong(_sky(), world_from_dome)
    inside = frame["primId"][..., 0] >= 0
    n = frame["normal"][..., :3][inside]
    expect = 0.8 * sh.sh_irradiance(coeffs, n) / np.pi
    got = frame["color"][..., :3][inside]
    assert np.allclose(got, expect, rtol=0.02, atol=0.005)
    # the sky's top is redder than its bottom: so is the sphere
    top = n[:, 1] > 0.7
    assert got[top, 0].mean() > 1.3 * got[n[:, 1] < -0.7, 0].mean()


@pytest.mark.parametrize("sigma_a", [1e-7, 0.5])
def test_a_translucent_sphere_in_a_uniform_dome_reads_its_slab_shares(ctx, tmp_path, sigma_a):
    """The dome as its SH alone (domeSamples 0, the seed model's dome): uniform L = 1 around
    a 1 mm sphere (mean chord ≈ 4/3 mm, σ per mm): every
    pixel reads A·(R(c̄) + T(c̄)) — the medium's albedo times the shares its slab reflects
    and passes (numpy twins); without absorption that is what interacts (≈ 1: the sphere
    reads the dome). With translucency off the surface is the semi-infinite medium, A."""
    stage = _stage(tmp_path, texture=False)
    UsdGeom.SetStageMetersPerUnit(stage, 0.001)
    add_translucent(stage, "/World/sphere", "marble", sigma_s=(5.0, 5.0, 5.0),
                    sigma_a=(sigma_a,) * 3)
    frame = render(stage, RenderSettings(width=32, pixel_samples=1, dome_samples=0), ctx=ctx,
                   aovs=("color", "primId"))
    inside = frame["primId"][..., 0] >= 0
    tm = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    chord = mean_chord(tm.vertices, tm.faces)
    s, a = [5.0], [sigma_a]
    albedo = medium_albedo(s, a)[0]
    share = slab_reflectance_factor(chord, s, a)[0] + slab_transmission_factor(chord, s, a)[0]
    got = frame["color"][..., :3][inside]
    assert np.allclose(got, albedo * share, rtol=0.01)
    if sigma_a < 1e-6:
        assert albedo * share == pytest.approx(1.0, abs=0.01)
        assert slab_transmission_factor(chord, s, a)[0] > 0.15    # a fifth crossed
    off = render(stage, RenderSettings(width=32, pixel_samples=1, translucency=False,
                                       dome_samples=0), ctx=ctx)
    assert np.allclose(off["color"][..., :3][inside], albedo, rtol=0.01)


@pytest.mark.parametrize("model", ["banterle", "tsm"])
def test_a_local_light_that_adds_no_glow_is_named_once(ctx, tmp_path, caplog, model):
    """The seed's model: a shadowless local light adds no translucency; tsm: a local light
    inside the translucent prims' bounds has no capture view. Both are named once, not
    once per frame."""
    from delegate.render.renderer import Renderer
    from delegate.usd.camera import find_camera
    from delegate.usd.scene_delegate import UsdSceneDelegate
    stage = _stage(tmp_path, texture=False, radiance=0.0)
    add_translucent(stage, "/World/sphere", "marble")
    light = UsdLux.SphereLight.Define(stage, "/World/lamp")
    light.CreateRadiusAttr(0.0)
    inside = model == "tsm"                   # at the sphere's centre: inside its bounds
    UsdGeom.Xformable(light).AddTranslateOp().Set(Gf.Vec3d(0.0, 0.0, 0.0 if inside else -4.0))
    light.CreateIntensityAttr(10.0)
    UsdLux.ShadowAPI.Apply(light.GetPrim()).CreateShadowEnableAttr(False)
    settings = RenderSettings(width=16, pixel_samples=1, translucency_model=model,
                              quality="final")
    delegate = UsdSceneDelegate(stage, settings, "<memory>")
    renderer = Renderer(settings, ctx=ctx)
    try:
        snapshot, dirty = delegate.sync(0.0)
        camera = find_camera(stage, "/World/main_cam", settings, 0.0)
        with caplog.at_level("WARNING"):
            for _ in range(2):
                renderer.render(snapshot, camera, dirty)
    finally:
        renderer.close()
        delegate.close()
    named = [r for r in caplog.records if "/World/lamp" in r.getMessage()]
    assert len(named) == 1
    assert ("inside the translucent prims' bounds" if inside else "no translucency") in \
        named[0].getMessage()
