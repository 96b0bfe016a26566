"""The light registry (delegate/lighting/kinds.py): every entry's parts exist and agree —
its include, its GLSL sample function against its numpy twin, its reader on a real stage
(sizes from the transform's scale, normalize by the world area), its shadow layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pxr import Usd, UsdLux

from delegate.gl.shaders import glsl_root
from delegate.gl.uniforms import set_uniforms
from delegate.lighting.kinds import LIGHT_KINDS, USD_LIGHT_TYPES, glsl_kinds, kind_of
from delegate.lighting.layout import layout_lights
from delegate.snapshot import LightData, LightType
from delegate.usd.diagnostics import Diagnostics
from delegate.usd.light import read_light

HARNESS = "../tests/glsl/light_sample.comp"


def _aimed(position, axis, scale=1.0):
    from delegate.geometry.camera_math import look_at
    m = look_at(position, np.asarray(position) + np.asarray(axis), [0.0, 1.0, 0.0])
    return m @ np.diag([scale, scale, scale, 1.0])


LIGHTS = [
    LightData("/d", LightType.DISTANT, _aimed([0, 0, 0], [-0.3, -0.5, -1.0]), (1, 1, 1),
              (1, 1, 1), irradiance=(2.0, 1.5, 1.0)),
    LightData("/p", LightType.SPHERE, _aimed([0.5, 2.0, 1.0], [0, -1, 0]), (1, 1, 1),
              (1, 1, 1), intensity=(3.0, 2.0, 1.0), radius=0.1),
    LightData("/s", LightType.SPHERE, _aimed([0.5, 2.0, 1.0], [0, -1, 0]), (1, 1, 1),
              (1, 1, 1), intensity=(3.0, 2.0, 1.0), cone_angle=30.0, cone_softness=0.3),
    LightData("/r", LightType.RECT, _aimed([-1.0, 1.5, 0.5], [0.4, -1, -0.2]), (1, 1, 1),
              (1, 1, 1), intensity=(2.0, 2.0, 2.0), width=0.5, height=0.3),
    LightData("/k", LightType.DISK, _aimed([1.0, 1.0, -1.0], [-0.5, -1, 0.5]), (1, 1, 1),
              (1, 1, 1), intensity=(1.0, 2.0, 3.0), radius=0.2),
    LightData("/c", "cylinder", _aimed([0.3, 1.2, -0.4], [0.2, -1, 0.1]), (1, 1, 1),
              (1, 1, 1), intensity=(2.0, 1.0, 0.5), radius=0.05, width=0.8),
]


def test_every_entry_has_its_include_and_a_light_to_test():
    shaded = {k.glsl for k in LIGHT_KINDS.values() if k.glsl}
    assert shaded == set(glsl_kinds())
    for kind in LIGHT_KINDS.values():
        if kind.glsl:
            text = (glsl_root() / kind.include).read_text()
            assert f"LightSample light_sample_{kind.glsl}(int i, vec3 x)" in text
        assert kind.shadow_faces in (0, 1, 6)
        assert kind.ambient == (kind.shadow_faces == 0)
    tested = {kind_of(light).glsl for light in LIGHTS}
    assert tested == shaded


@pytest.mark.gl
def test_glsl_sample_functions_equal_their_numpy_twins(ctx, program_cache):
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.0, 1.0, (500, 3)) * [2.0, 0.5, 2.0]
    layout = layout_lights(LIGHTS, (np.full(3, -2.0), np.full(3, 2.0)), 64)
    prog = program_cache.compute(HARNESS, layout.light_defines())
    set_uniforms(prog, layout.uniforms())
    data = np.c_[points, np.zeros(len(points))].astype("f4")
    inputs, out = ctx.buffer(data.tobytes()), ctx.buffer(reserve=len(points) * 32)
    try:
        inputs.bind_to_storage_buffer(0)
        out.bind_to_storage_buffer(1)
        for i, light in enumerate(layout.lights):
            set_uniforms(prog, {"u_count": len(points), "u_light": i})
            prog.run((len(points) + 63) // 64)
            ctx.memory_barrier()
            got = np.frombuffer(out.read(), "f4").reshape(-1, 2, 4)[:, :, :3]
            to, e = kind_of(light).sample(light, points)
            # (3e-4: an area light's polygon sum cancels in float32)
            np.testing.assert_allclose(got[:, 0], to, atol=3e-4, err_msg=light.prim_path)
            np.testing.assert_allclose(got[:, 1], e, rtol=2e-4, atol=1e-6,
                                       err_msg=light.prim_path)
            if light.is_spot:                   # the cone: lit inside, dark outside
                assert (e.sum(axis=1) == 0).any() and (e.sum(axis=1) > 0).any()
    finally:
        inputs.release()
        out.release()


def _read(prim, world):
    return read_light(prim, Usd.TimeCode.Default(), world, Diagnostics("<test>"))


@pytest.mark.parametrize("scale", [1.0, 2.5])
def test_readers_size_every_local_light_by_its_transform(scale):
    """UsdLux: a light's transform scales its emitter. Normalized, the radiance is the
    intensity over the world area; the intensity J = L × the projected world area."""
    stage = Usd.Stage.CreateInMemory()
    world = np.diag([scale, scale, scale, 1.0])
    sphere = UsdLux.SphereLight.Define(stage, "/s")
    sphere.CreateRadiusAttr(0.2)
    rect = UsdLux.RectLight.Define(stage, "/r")
    rect.CreateWidthAttr(0.4)
    rect.CreateHeightAttr(0.3)
    disk = UsdLux.DiskLight.Define(stage, "/k")
    disk.CreateRadiusAttr(0.25)
    tube = UsdLux.CylinderLight.Define(stage, "/c")
    tube.CreateLengthAttr(0.6)
    tube.CreateRadiusAttr(0.05)
    for light in (sphere, rect, disk, tube):
        light.CreateIntensityAttr(5.0)
        light.CreateNormalizeAttr(True)
    s, r, k, c = (_read(p.GetPrim(), world) for p in (sphere, rect, disk, tube))
    assert s.radius == pytest.approx(0.2 * scale)
    assert s.radiance[0] == pytest.approx(5.0 / (4 * math.pi * (0.2 * scale) ** 2))
    assert s.intensity[0] == pytest.approx(s.radiance[0] * math.pi * (0.2 * scale) ** 2)
    assert (r.width, r.height) == pytest.approx((0.4 * scale, 0.3 * scale))
    assert r.intensity[0] == pytest.approx(5.0)          # normalized: J = L·A = intensity
    assert k.radius == pytest.approx(0.25 * scale) and k.intensity[0] == pytest.approx(5.0)
    assert (c.width, c.radius) == pytest.approx((0.6 * scale, 0.05 * scale))
    side = 2 * math.pi * (0.05 * scale) * (0.6 * scale)            # no caps
    assert c.radiance[0] == pytest.approx(5.0 / side)
    assert c.intensity[0] == pytest.approx(c.radiance[0] * 2 * (0.05 * scale) * (0.6 * scale))
    assert set(USD_LIGHT_TYPES) >= {"SphereLight", "RectLight", "DiskLight", "DistantLight",
                                    "DomeLight", "CylinderLight"}


def test_shadow_layout_follows_each_kind():
    layout = layout_lights(LIGHTS, (np.full(3, -2.0), np.full(3, 2.0)), 64)
    per_light = [sum(1 for light, _ in layout.tiles if light == i)
                 for i in range(len(layout.lights))]
    assert per_light == [kind_of(light).shadow_faces for light in layout.lights]


@pytest.mark.gl
@pytest.mark.parametrize("usd_type", sorted(t for t, k in USD_LIGHT_TYPES.items() if not k.ambient))
def test_every_usd_light_type_renders_its_twin_on_a_lambert_plane(usd_type, tmp_path):
    """Each registry entry end to end, nothing per type: a prim of its UsdLux type with the
    schema's defaults (intensity 3, normalized) aimed at a grey Lambert plane, read, laid out, shaded by
    the forward pass — each pixel ρ/π·E·cos of its numpy twin at the plane point."""
    from pxr import Gf, UsdGeom

    from delegate.api import render
    from tests.delegate.reference import light_scenes as S
    stage = S.plane_stage()
    prim = stage.DefinePrim("/World/light", usd_type)
    UsdLux.LightAPI(prim).CreateIntensityAttr(3.0)
    UsdLux.LightAPI(prim).CreateNormalizeAttr(True)
    UsdGeom.Xformable(prim).AddTransformOp().Set(
        Gf.Matrix4d(_aimed([1.0, 1.2, 0.3], [-1.0, -1.2, -0.3]).T.tolist()))
    path = tmp_path / "light.usda"
    stage.GetRootLayer().Export(str(path))
    size = 24
    frame = render(str(path), camera="/World/cam", width=size, height=size, pixel_samples=1)
    got = frame["color"][..., :3].astype(float)
    snap, cam = S.read(stage, size)
    light = snap.lights[0]
    p = S.plane_points(cam, size, sub=1)[:, :, 0]
    to, e = kind_of(light).sample(light, p.reshape(-1, 3))
    expect = (S.ALBEDO / math.pi * e * np.maximum(to[:, 1:2], 0.0)).reshape(size, size, 3)
    assert expect.mean() > 1e-3
    np.testing.assert_allclose(got.mean(axis=(0, 1)), expect.mean(axis=(0, 1)), rtol=0.02)
    np.testing.assert_allclose(got, expect, rtol=0.05, atol=0.02 * expect.max())


@pytest.mark.parametrize("kind", [LightType.RECT, LightType.DISK])
def test_area_lights_give_lamberts_irradiance_in_their_near_field(kind):
    """A 1 × 0.6 rect (or r 0.4 disk) of radiance 1, 0.3 above a plane and facing it: the
    twin's n·E equals Lambert's polygon formula, where J·cos/r² from the centre is far off."""
    from tests.delegate.reference.light_scenes import polygon_irradiance
    m = _aimed([0.0, 0.3, 0.0], [0.0, -1.0, 0.0])
    if kind == LightType.RECT:
        light = LightData("/r", kind, m, (1, 1, 1), (1, 1, 1), intensity=(0.6,) * 3,
                          width=1.0, height=0.6)
        corners = [(m @ [x * 0.5, y * 0.3, 0, 1])[:3] for x, y in
                   ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    else:
        a = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
        area = 8 * 0.4 ** 2 * np.sin(2 * np.pi / 16)          # the 16-gon's
        light = LightData("/k", kind, m, (1, 1, 1), (1, 1, 1), intensity=(area,) * 3,
                          radius=0.4)
        corners = [(m @ [0.4 * np.cos(t), 0.4 * np.sin(t), 0, 1])[:3] for t in a]
    g = np.linspace(-0.8, 0.8, 9)
    points = np.array([[x, 0.0, z] for x in g for z in g])
    to, e = kind_of(light).sample(light, points)
    got = e[:, 0] * np.maximum(to[:, 1], 0.0)
    exact = polygon_irradiance(points, [0, 1, 0], corners, 1.0)
    np.testing.assert_allclose(got, exact, rtol=1e-6, atol=1e-9)
    v = light.position - points
    r2 = (v * v).sum(axis=1)
    point_model = light.intensity[0] * (v[:, 1] / np.sqrt(r2)) ** 2 / r2
    assert np.max(np.abs(point_model / exact - 1.0)) > 0.3
