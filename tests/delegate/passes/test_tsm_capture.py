"""The tsm capture pass (passes/tsm_capture.py): what it writes, checked against the
geometry it saw, and the gather's mip levels."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.gl.mips import read_level
from delegate.passes.tsm_capture import KERNEL_EXTENT, gather_levels
from delegate.snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from tests.delegate.render.snapshots import (
    distant_light,
    ortho_camera,
    point_light,
    snapshot,
    sphere,
)

# the translucency model's own passes, not the per-prim plan (tests/delegate/translucency)
RENDER_DEFAULTS = {"quality": "final"}

pytestmark = pytest.mark.gl
RADIUS, E = 1.0, 2.5


def _render(renderer_factory, to_light, size=128, light=None, **kw):
    mat = MaterialData("/Looks/skin", PreviewSurfaceData(), TranslucentData(
        (0.74, 0.88, 1.01), (0.032, 0.17, 0.48), 1.3, mm_per_unit=10.0))
    snap = snapshot([sphere(radius=RADIUS, subdivisions=5, material="/Looks/skin")],
                    [light or distant_light(to_light, E)], [mat])
    r = renderer_factory(width=32, pixel_samples=1, tsm_size=size, **kw)
    r.render(snap, ortho_camera([0, 0, 5], [0, 0, 0]), aovs=("color",))
    flux, wpos, _, _, back = (np.frombuffer(t.read(), "f4").reshape(t.height, t.width, -1)
                        for t in r.tsm_capture.textures())
    return r, flux, wpos, back


def test_capture_holds_the_flux_the_sphere_intercepts(renderer_factory):
    L = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    _r, flux, wpos, back = _render(renderer_factory, L)
    # every beam the sphere's silhouette stops enters: Σ Φ = E·π R² (icosphere: −0.3%)
    assert flux[..., :3].sum() == pytest.approx(3 * E * np.pi * RADIUS ** 2, rel=0.01)
    # entry positions lie on the lit hemisphere
    w = wpos[..., 3] > 0
    x = wpos[w, :3] / wpos[w, 3:]
    assert np.abs(np.linalg.norm(x, axis=1) - RADIUS).max() < 0.01
    assert (x @ L).min() > -0.02
    # the chord through the centre is the diameter
    h, wd = flux.shape[:2]
    c = (h // 2, wd // 2)
    chord = back[c[0], c[1], 0] - flux[c[0], c[1], 3]
    assert chord == pytest.approx(2 * RADIUS, rel=0.01)


@pytest.mark.parametrize("distance", [2.5, 6.0])
def test_a_point_light_capture_holds_the_flux_its_cone_sends(renderer_factory, distance):
    """A point light of intensity J at distance D: the sphere intercepts the flux of the
    cone it subtends, J·2π(1 − cos θ) with sin θ = R/D (perspective texels: J·r²·Ω each);
    entries lie on the part of the sphere the light sees (x·L ≥ R/D from its centre)."""
    J = 4.0
    L = np.array([0.2, 0.3, 1.0]) / np.linalg.norm([0.2, 0.3, 1.0])
    _r, flux, wpos, back = _render(renderer_factory, None, size=256,
                                   light=point_light(L * distance, J))
    theta = np.arcsin(RADIUS / distance)
    expected = 3 * J * 2.0 * np.pi * (1.0 - np.cos(theta))
    assert flux[..., :3].sum() == pytest.approx(expected, rel=0.015)
    w = wpos[..., 3] > 0
    x = wpos[w, :3] / wpos[w, 3:]
    assert np.abs(np.linalg.norm(x, axis=1) - RADIUS).max() < 0.01
    assert (x @ L).min() > RADIUS * (RADIUS / distance) - 0.03
    # the metric is the distance from the light: the ray through the centre enters at
    # D − R and leaves at D + R
    h, wd = flux.shape[:2]
    assert flux[h // 2, wd // 2, 3] == pytest.approx(distance - RADIUS, rel=0.01)
    assert back[h // 2, wd // 2, 0] - flux[h // 2, wd // 2, 3] == pytest.approx(
        2 * RADIUS, rel=0.01)


def test_capture_mip_levels_preserve_total_flux(renderer_factory):
    r, flux, *_ = _render(renderer_factory, [0, 0, 1], size=64)
    tex = r.tsm_capture.textures()[0]
    level3 = read_level(r.param.ctx, tex, 3)
    assert level3[..., :3].sum() * 64 == pytest.approx(flux[..., :3].sum(), rel=1e-4)


def test_gather_levels_reach_the_kernel_extent():
    size, texel = 256, 0.1
    for sigma_tr in (0.05, 0.3, 2.0, 50.0):
        n = gather_levels(size, texel, sigma_tr)
        reach = (1 << (n - 1)) * texel
        assert 1 <= n <= 7
        if n < 7:
            assert reach >= KERNEL_EXTENT / sigma_tr
        if n > 1:
            assert (1 << (n - 2)) * texel < KERNEL_EXTENT / sigma_tr
