"""One bounce off the opaque surfaces (passes/rsm.py, glsl/include/rsm.glsl): a downward
patch above a lit floor receives the floor's radiosity as the floor's view from it gives
(the numpy twin of the bounce summed over the map's floor), the walk's twin reproduces
the shader on the map it read, and a lone floor lights nothing. The patch is a medium's
(translucent prims are receivers, not emitters: the map holds the floor alone), seen
with translucency off: its surface is its medium's albedo."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.gl.mips import read_level
from delegate.passes.rsm import RSM_REACH
from delegate.shading.bounce import bounce_irradiance, gathered_irradiance
from delegate.shading.medium import surface_albedo
from delegate.snapshot import MaterialData, TranslucentData
from tests.delegate.render.snapshots import (
    distant_light,
    lambert,
    perspective_camera,
    quad,
    snapshot,
)

pytestmark = pytest.mark.gl
E, FLOOR_ALBEDO, HEIGHT, HALF = 2.0, 0.5, 0.25, 0.1
TO_LIGHT = np.array([0.6, 1.0, 0.0]) / np.linalg.norm([0.6, 1.0, 0.0])
CAMERA = perspective_camera([0.0, 0.02, 0.0], [0.0, HEIGHT, 0.0], focal=5.0,
                            aperture=(2.0, 2.0), up=(0, 0, 1))


PATCH = MaterialData("/Looks/patch", translucent=TranslucentData(
    (0.74, 0.88, 1.01), (0.032, 0.17, 0.48), 1.3, mm_per_unit=10.0))


def _scene():
    floor = quad("/World/floor", (0.0, 0.0, 0.0), 10.0, normal_axis=1, material="/Looks/floor")
    patch = quad("/World/patch", (0.0, HEIGHT, 0.0), HALF, normal_axis=1,
                 material="/Looks/patch")
    # both double-sided: the patch's underside (seen from below) gets no direct light
    return snapshot([floor, patch], [distant_light(TO_LIGHT, E)],
                    [lambert("/Looks/floor", FLOOR_ALBEDO), PATCH])


def _expected_irradiance() -> float:
    """The twin summed over the floor the map covers: the square of the light's
    orthographic view around the bounce region (the patch's sphere × RSM_REACH), each
    floor element of radiosity ρE·cos θ_L, minus the patch's shadow."""
    radius = np.sqrt(2.0) * HALF * RSM_REACH
    n = 600
    s = np.linspace(-2.5 * radius, 2.5 * radius, n)
    x, z = np.meshgrid(s, s)
    p = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    centre = np.array([0.0, HEIGHT, 0.0])
    # inside the map: the projection along the light within ±radius of the centre's
    u = np.cross(TO_LIGHT, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(TO_LIGHT, u)
    rel = p - centre
    inside = (np.abs(rel @ u) <= radius) & (np.abs(rel @ v) <= radius)
    # the patch's shadow: the floor points whose ray to the light crosses the patch
    hit = p + TO_LIGHT[None] * (HEIGHT / TO_LIGHT[1])
    shadow = (np.abs(hit[:, 0]) <= HALF) & (np.abs(hit[:, 2]) <= HALF)
    area = (s[1] - s[0]) ** 2
    power = FLOOR_ALBEDO * E * TO_LIGHT[1] * area * (inside & ~shadow)
    normals = np.tile([0.0, 1.0, 0.0], (len(p), 1))
    e = bounce_irradiance(centre, [0.0, -1.0, 0.0], p, normals, power[:, None])
    return float(e[0])


def test_a_patch_above_a_lit_floor_receives_its_bounce(renderer_factory):
    cam = CAMERA                                # from below: the patch fills the frame
    r = renderer_factory(width=16, pixel_samples=1, translucency=False)
    frame = r.render(_scene(), cam)
    assert frame.stats["passes"]["rsm"] == 1
    got = frame["color"][4:12, 4:12, :3].astype(np.float64)
    albedo = surface_albedo(PATCH.translucent)
    expected = albedo / np.pi * _expected_irradiance()
    assert expected[0] > 0.25 * albedo[0] / np.pi * FLOOR_ALBEDO * E     # a real share
    np.testing.assert_allclose(got, np.broadcast_to(expected, got.shape), rtol=0.06)
    # the walk's numpy twin on the map the shader read
    st = r.rsm.state
    levels = [tuple(read_level(r.ctx, t, level).astype(np.float64)
                    for t in r.rsm.textures()) for level in range(st.levels)]
    twin = gathered_irradiance([0.0, HEIGHT, 0.0], [0.0, -1.0, 0.0], levels,
                               st.clip_from_world[0], st.texels[0])
    np.testing.assert_allclose(got[4, 4], albedo / np.pi * twin, rtol=5e-3)   # ~centre
    off = renderer_factory(width=16, pixel_samples=1, translucency=False,
                           bounce=False).render(_scene(), cam)
    assert off["color"][4:12, 4:12, :3].max() < 1e-6        # no other light reaches it


def test_a_lone_floor_gets_no_bounce(renderer_factory):
    floor = quad("/World/floor", (0.0, 0.0, 0.0), 10.0, normal_axis=1, material="/Looks/f")
    snap = snapshot([floor], [distant_light(TO_LIGHT, E)], [lambert("/Looks/f", 0.5)])
    cam = perspective_camera([0.0, 2.0, 2.0], [0.0, 0.0, 0.0])
    on = renderer_factory(width=16, pixel_samples=1).render(snap, cam)["color"]
    off = renderer_factory(width=16, pixel_samples=1, bounce=False).render(snap, cam)["color"]
    np.testing.assert_allclose(on, off, atol=1e-6)           # a plane cannot light itself
    np.testing.assert_allclose(off[..., 0], 0.5 / np.pi * E * TO_LIGHT[1], rtol=1e-4)
