"""Every exported light type end to end: a tiny Mitsuba render (16², 16 spp) of a grey
Lambert plane or sphere authored in USD, read by the delegate, exported, against the
closed-form irradiance of that light (E = I cos θ / d², πL (r/d)² cos θ for a sphere,
Lambert's polygon formula for a rect or disk, ρ·L under a constant dome, ρL(1 + n·p)/2
under a bright hemisphere). Needs Mitsuba (tests.conftest.require: fails in CI)."""

import importlib.util
import math

import numpy as np
import pytest
from pxr import UsdGeom

from delegate.bench import look_stage as L
from delegate.reference.mitsuba_export import export_scene
from tests.conftest import require

from . import light_scenes as S

SIZE, SPP = 16, 16
AGREEMENT = 0.03           # mean over the lit pixels (Monte Carlo noise at 16 spp ≈ 1%)
LIGHT_POS = np.array([1.0, 1.2, 0.3])     # every light stays outside the camera's view


@pytest.fixture(scope="module")
def mitsuba_render():
    require(importlib.util.find_spec("mitsuba") is not None,
            "Mitsuba 3 is not installed (pip install 'hdjade[reference]')")
    from delegate.reference.render import render_halves

    def render(stage, spp=SPP):
        snap, cam = S.read(stage, SIZE)
        a, b = render_halves(export_scene(snap, cam, SIZE), spp)
        return (a + b) / 2.0, snap, cam
    return render


def _plane_radiance(E):
    return S.ALBEDO / math.pi * E


def _agree(image, expected, mask=None):
    mask = np.ones(expected.shape[:2], bool) if mask is None else mask
    ratio = image[mask].mean(axis=0) / expected[mask].mean()
    assert np.allclose(ratio, 1.0, atol=AGREEMENT), ratio


def test_sphere_light_scaled_as_usdlux_says(mitsuba_render):
    """Authored r 0.125 under scale 2, normalized: a sphere of r 0.25 and L = I/(4π·0.25²)."""
    stage = S.plane_stage()
    L.sphere_light(stage, "/World/ball", LIGHT_POS, 0.125, 10.0, scale=2.0)
    image, _, cam = mitsuba_render(stage)
    p = S.plane_points(cam, SIZE)
    to = LIGHT_POS - p
    d = np.linalg.norm(to, axis=-1)
    radiance = 10.0 / (4 * math.pi * 0.25 ** 2)
    E = math.pi * radiance * (0.25 / d) ** 2 * to[..., 1] / d
    _agree(image, _plane_radiance(E).mean(axis=-1))


def test_rect_light_emits_down_its_minus_z(mitsuba_render):
    stage = S.plane_stage()
    light = L.rect_light(stage, "/World/softbox", [1.2, 1.0, -0.2], 0.8, 0.5, 6.0, scale=1.5)
    image, snap, cam = mitsuba_render(stage)
    m = snap.lights[0].world_from_light
    corners = [(m @ [x * 0.4, y * 0.25, 0, 1])[:3] for x, y in ((-1, -1), (1, -1), (1, 1),
                                                               (-1, 1))]
    radiance = 6.0 / (0.8 * 0.5 * 1.5 ** 2)           # normalized by the world area
    E = S.polygon_irradiance(S.plane_points(cam, SIZE), [0, 1, 0], corners, radiance)
    _agree(image, _plane_radiance(E).mean(axis=-1))
    assert light.GetPrim().IsValid()


def test_disk_light(mitsuba_render):
    stage = S.plane_stage()
    L.disk_light(stage, "/World/disk", [-1.0, 1.1, 0.2], 0.3, 5.0)
    image, snap, cam = mitsuba_render(stage)
    m = snap.lights[0].world_from_light
    a = np.linspace(0, 2 * np.pi, 512, endpoint=False)
    corners = [(m @ [0.3 * np.cos(t), 0.3 * np.sin(t), 0, 1])[:3] for t in a]
    E = S.polygon_irradiance(S.plane_points(cam, SIZE), [0, 1, 0], corners,
                             5.0 / (math.pi * 0.09))
    _agree(image, _plane_radiance(E).mean(axis=-1))


def test_spot_light_hard_cone(mitsuba_render):
    stage = S.plane_stage()
    L.spot_light(stage, "/World/spot", [0.0, 1.5, 0.0], 12.0, 8.0)
    image, _, cam = mitsuba_render(stage)
    p = S.plane_points(cam, SIZE)
    to = np.array([0.0, 1.5, 0.0]) - p
    d = np.linalg.norm(to, axis=-1)
    cos = to[..., 1] / d
    inside = cos >= math.cos(math.radians(12.0))
    E = np.where(inside, 8.0 * cos / d ** 2, 0.0)
    lit, dark = inside.all(axis=-1), ~inside.any(axis=-1)
    assert lit.sum() > 20 and dark.sum() > 20
    _agree(image, _plane_radiance(E).mean(axis=-1), lit)
    assert image[dark].max() == 0.0


def test_constant_dome_over_a_lambert_sphere(mitsuba_render):
    stage = S.sphere_stage()
    L.dome_light(stage, "/World/dome", 0.8)
    image, _, cam = mitsuba_render(stage)
    _, hit = S.sphere_normals(cam, SIZE)
    on, off = hit.all(axis=-1), ~hit.any(axis=-1)
    _agree(image, np.full((SIZE, SIZE), S.ALBEDO * 0.8), on)
    np.testing.assert_allclose(image[off], 0.8, rtol=1e-5)        # the dome itself


def test_textured_dome_hemisphere_with_rotation(mitsuba_render, tmp_path):
    """A texture bright (L = 1) above the dome's horizon, black below, the dome turned 90°
    about X so its pole points at the camera (+Z): a Lambert sphere reads ρ(1 + n_z)/2."""
    from delegate.frame import Frame
    from delegate.io.exr import write_exr
    h, w = 64, 128
    rgba = np.zeros((h, w, 4), np.float32)
    rgba[: h // 2, :, :3] = 1.0
    rgba[..., 3] = 1.0
    write_exr(tmp_path / "hemi.exr", Frame(w, h, {"color": rgba}, {}), pixel_type="float")
    stage = S.sphere_stage()
    dome = L.dome_light(stage, "/World/dome", 1.0, texture=tmp_path / "hemi.exr")
    UsdGeom.Xformable(dome.GetPrim()).AddRotateXOp().Set(90.0)
    image, _, cam = mitsuba_render(stage)
    n, hit = S.sphere_normals(cam, SIZE)
    on = hit.all(axis=-1)
    expected = (S.ALBEDO * (1 + n[..., 2]) / 2).mean(axis=-1)
    _agree(image, expected, on)
    centre = np.zeros_like(on)
    centre[6:10, 6:10] = True
    _agree(image, expected, centre)


def test_dome_texel_reads_the_same_in_mitsuba(mitsuba_render, tmp_path):
    """Mitsuba's own envmap, loaded from the export, returns the bright texel of our
    lat-long image at the direction our reader assigns it, through the dome's rotation."""
    from delegate.frame import Frame
    from delegate.io.exr import write_exr
    from delegate.reference import render as R
    from delegate.shading.dome import latlong_direction
    h, w, i0, j0 = 32, 64, 41, 9
    rgba = np.full((h, w, 4), 0.1, np.float32)
    rgba[j0, i0, :3] = (50.0, 40.0, 30.0)
    write_exr(tmp_path / "spot.exr", Frame(w, h, {"color": rgba}, {}), pixel_type="float")
    stage = S.sphere_stage()
    dome = L.dome_light(stage, "/World/dome", 1.0, texture=tmp_path / "spot.exr",
                        rotate_y_deg=70.0)
    UsdGeom.Xformable(dome.GetPrim()).AddRotateXOp().Set(-25.0)
    snap, cam = S.read(stage, SIZE)
    scene = export_scene(snap, cam, SIZE)
    mi = R.mitsuba()
    loaded = mi.load_dict(R._resolve(scene, tmp_path, mi))
    emitter = next(e for e in loaded.emitters())
    r = snap.lights[0].world_from_light[:3, :3]
    r = r / np.linalg.norm(r, axis=0)
    d = r @ latlong_direction((i0 + 0.5) / w, (j0 + 0.5) / h)

    def radiance(direction):
        import drjit as dr
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.wi = mi.Vector3f(*(float(x) for x in -np.asarray(direction, float)))
        return np.array(emitter.eval(si)).ravel()[:3]
    np.testing.assert_allclose(radiance(d), (50.0, 40.0, 30.0), rtol=1e-3)
    off = r @ latlong_direction((i0 + 2.5) / w, (j0 + 0.5) / h)     # two texels over
    np.testing.assert_allclose(radiance(off), 0.1, rtol=1e-3)


def _cylinder_irradiance(points, centre, axis, length, radius, radiance, n=(0.0, 1.0, 0.0)):
    """E at ``points`` (…, 3) with normal ``n`` from an open cylinder's side of radiance L:
    ∫ L cos θ_p cos θ_s / d² dA over 256 × 64 patches."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    u = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    t = ((np.arange(256) + 0.5) / 256 - 0.5) * length
    a = (np.arange(64) + 0.5) / 64 * 2 * np.pi
    normals = (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)             # (64, 3)
    s = (centre + t[:, None, None] * axis + radius * normals[None]).reshape(-1, 3)
    ns = np.broadcast_to(normals[None], (256, 64, 3)).reshape(-1, 3)
    dA = 2 * np.pi * radius * length / len(s)
    flat = points.reshape(-1, 3)
    E = np.empty(len(flat))
    for k in range(0, len(flat), 256):
        w = s[None] - flat[k:k + 256, None]                                  # point → patch
        d2 = (w * w).sum(axis=-1)
        d = np.sqrt(d2)
        cos_p = np.maximum(w @ np.asarray(n), 0.0) / d
        cos_s = np.maximum(-(w * ns[None]).sum(axis=-1), 0.0) / d
        E[k:k + 256] = (radiance * cos_p * cos_s / d2).sum(axis=1) * dA
    return E.reshape(points.shape[:-1])


def test_cylinder_light_emits_from_its_side(mitsuba_render):
    """A CylinderLight (X axis, scaled ×1.5 along it, normalized by its side's area):
    Mitsuba's open cylinder and our line of points both deliver the side's integral."""
    from pxr import Gf, UsdLux

    from delegate.lighting.kinds import kind_of
    stage = S.plane_stage()
    light = UsdLux.CylinderLight.Define(stage, "/World/tube")
    light.CreateIntensityAttr(4.0)
    light.CreateNormalizeAttr(True)
    light.CreateLengthAttr(0.5)
    light.CreateRadiusAttr(0.04)
    xf = UsdGeom.Xformable(light.GetPrim())
    xf.AddTranslateOp().Set(Gf.Vec3d(*LIGHT_POS))
    xf.AddRotateYOp().Set(30.0)
    xf.AddScaleOp().Set(Gf.Vec3f(1.5, 1.0, 1.0))
    image, snap, cam = mitsuba_render(stage, spp=128)      # a thin emitter: noisier
    tube = snap.lights[0]
    assert tube.width == pytest.approx(0.75) and tube.radius == pytest.approx(0.04)
    radiance = 4.0 / (2 * math.pi * 0.04 * 0.75)
    axis = tube.world_from_light[:3, 0]
    p = S.plane_points(cam, SIZE)
    E = _cylinder_irradiance(p, tube.position, axis, 0.75, 0.04, radiance)
    _agree(image, _plane_radiance(E).mean(axis=-1))
    to, e = kind_of(tube).sample(tube, p.reshape(-1, 3))
    ours = (e.mean(axis=1) * np.maximum(to[:, 1], 0.0)).reshape(E.shape)
    np.testing.assert_allclose(ours.mean(axis=-1), E.mean(axis=-1), rtol=0.02)
