"""The default model's glow does not depend on resolution knobs, and it
fades without a stair-step edge (the demo's marble sphere)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from delegate.bench import scenes as S

# the translucency model's own passes, not the per-prim plan (tests/delegate/translucency)
RENDER_DEFAULTS = {"quality": "final"}


pytestmark = pytest.mark.gl
GLOW_MAX_CHANGE = 0.10          # the bar: ≤ 10% between the settings compared


def centimetre_sphere(material="skin1", angle=140.0, radius_mm=10.0):
    scene = S.build_scene("sphere")
    scene = dataclasses.replace(scene, mm_per_unit=radius_mm)
    return scene, S.suite_snapshot(scene, S.light_towards(angle), S.translucent_material(material))


def glow(renderer_factory, snap, scene, **settings):
    """The glow's total (Σ over the image of the coverage-weighted translucency AOV: the
    energy, whatever the edge pixels' coverage) and the frame."""
    f = renderer_factory(width=48, **settings).render(snap, scene.camera,
                                                      aovs=("color", "translucency"))
    return f["translucency"][..., :3].astype(np.float64).sum(axis=(0, 1)), f


@pytest.mark.parametrize("material", ["skin1", "marble"])
def test_glow_level_holds_across_shadow_map_sizes(renderer_factory, material):
    scene, snap = centimetre_sphere(material)
    low, _ = glow(renderer_factory, snap, scene, pixel_samples=1, shadow_map_size=512)
    high, _ = glow(renderer_factory, snap, scene, pixel_samples=1, shadow_map_size=4096)
    assert low.min() > 0
    assert np.abs(low / high - 1).max() <= GLOW_MAX_CHANGE, (low, high)


@pytest.mark.parametrize("material", ["skin1", "marble"])
def test_glow_level_holds_across_pixel_samples(renderer_factory, material):
    scene, snap = centimetre_sphere(material)
    one, _ = glow(renderer_factory, snap, scene, pixel_samples=1)
    four, _ = glow(renderer_factory, snap, scene, pixel_samples=4)
    assert np.abs(one / four - 1).max() <= GLOW_MAX_CHANGE, (one, four)


def test_glow_level_holds_across_capture_sizes(renderer_factory):
    """The default capture (256²) against 1024². At 128² blue moves by 19%: the single
    scattering's inside test misses the rim where the light grazes the sphere."""
    scene, snap = centimetre_sphere("skin1")
    small, _ = glow(renderer_factory, snap, scene, pixel_samples=1, tsm_size=256)
    large, _ = glow(renderer_factory, snap, scene, pixel_samples=1, tsm_size=1024)
    assert np.abs(small / large - 1).max() <= GLOW_MAX_CHANGE, (small, large)


def test_glow_has_no_shadow_texel_edges(renderer_factory):
    """The demo's stair-step was the seed's glow following shadow-map texels (it moves
    when the map's resolution does): the default's glow, pixel by pixel, does not depend
    on shadowMapSize. A 2 cm-radius marble sphere back-lit from above-behind (the demo's
    marble sphere); measured relative RMS difference 512 vs 4096: default 0.02, seed 0.58."""
    scene, snap = centimetre_sphere("marble", angle=150.0, radius_mm=20.0)
    def image(size):
        f = renderer_factory(width=64, pixel_samples=2, shadow_map_size=size).render(
            snap, scene.camera, aovs=("color", "translucency"))
        return f["translucency"][..., :3].mean(-1).astype(np.float64), f["color"][..., 3] > 0.999
    (low, mask), (high, _) = image(512), image(4096)
    assert high[mask].max() > 0
    rel = np.sqrt(((low - high)[mask] ** 2).mean() / (high[mask] ** 2).mean())
    assert rel <= GLOW_MAX_CHANGE, rel


def test_backlit_slab_glow_has_no_capture_grid(renderer_factory):
    """A skin slab 4 mm thick, 4 cm wide, lit straight from behind: away from its edges
    the glow is flat. The walk's coarse levels must not print their texel grid on it
    (flux handed between levels stays where it is; the four samples of a pixel share one
    walk). Measured high-frequency residual: 0.9% (1 sample), 1.5% (2×2); without the
    first measure 5.3%."""
    import scipy.ndimage as nd
    import trimesh

    from delegate.geometry.camera_math import look_at
    from delegate.snapshot import CameraData, Projection
    tm = trimesh.creation.box([4.0, 4.0, 0.4])
    scene = S.SuiteScene("slab", S.triangle_mesh("/World/slab", tm, smooth=False),
                         CameraData("/cam", look_at([0, 0, 10], [0, 0, 0], [0, 1, 0]),
                                    Projection.ORTHOGRAPHIC, 5.0, 2.0, 2.0, near=0.1, far=100.0),
                         10.0)
    snap = S.suite_snapshot(scene, S.light_towards(180.0), S.translucent_material("skin1"))
    for samples in (1, 2):
        f = renderer_factory(width=64, pixel_samples=samples).render(
            snap, scene.camera, aovs=("color", "translucency"))
        g = f["translucency"][..., :3].mean(-1).astype(np.float64)
        assert g.min() > 0                                   # the view is inside the slab
        residual = np.abs(g - nd.gaussian_filter(g, 3.0, mode="nearest"))[8:-8, 8:-8]
        assert residual.max() / g.mean() <= 0.02, (samples, residual.max() / g.mean())


def test_single_scattering_matches_its_twin_on_a_backlit_slab(renderer_factory):
    """The single-scattering part of the default's translucency (what ``tsmSingleScatter``
    adds) at the centre of a 2 mm skin slab lit straight from behind, seen straight on:
    the numpy twin with the slab's exact geometry (in matter for s ≤ h, d_in = h − s)."""
    from delegate.shading.tsm import single_scatter

    from .stability_scenes import slab
    h = 1.0                                        # scene units (mm_per_unit 2: 2 mm)
    scene = slab(h)
    mat = S.translucent_material("skin1")
    snap = S.suite_snapshot(scene, S.light_towards(180.0), mat)
    trans = snap.materials[mat.prim_path].translucent
    frames = [renderer_factory(width=33, pixel_samples=1, tsm_single_scatter=on).render(
        snap, scene.camera, aovs=("color", "translucency")) for on in (True, False)]
    got = (frames[0]["translucency"] - frames[1]["translucency"])[16, 16, :3].astype(np.float64)
    def inside(y):
        return y[2] + h / 2 if -h / 2 <= y[2] <= h / 2 else -1.0
    want = single_scatter([0, 0, h / 2], [0, 0, 1], [0, 0, 1], [0, 0, -1], [S.IRRADIANCE] * 3,
                          trans.sigma_s_scene, trans.sigma_a_scene, inside)
    assert want.min() > 0
    np.testing.assert_allclose(got, want, rtol=0.02)
    # and the analytic single scattering through the slab, ∫₀ʰ e^(−σ_t h) ds = h e^(−σ_t h):
    # four midpoints over 3.5 free paths of red: within 20% of it
    st = trans.sigma_s_scene + trans.sigma_a_scene
    exact = S.IRRADIANCE * trans.sigma_s_scene / (4 * np.pi) * h * np.exp(-st * h)
    assert np.all(np.abs(want / exact - 1) < 0.2), (want, exact)
