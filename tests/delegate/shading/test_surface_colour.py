"""The surface colour follows the medium. The default surface term of a
JadeTranslucent prim authored as users author it (diffuseColor 0.8, ior 1.3) against
Mitsuba renders of a semi-infinite slab of the same medium (scenes/reference/), and a
front-lit render's response to metersPerUnit against the path tracer's."""

from __future__ import annotations

import numpy as np
import pytest

from delegate.bench.reference_cases import (
    SLAB_MATERIALS,
    UNIT_SPHERE_MPU,
    case_snapshot,
)

pytestmark = pytest.mark.gl
SLAB_TOLERANCE = 0.02           # the bar: medium albedo vs the slab reference
# front-lit sphere, mean colour vs the path tracer; measured worst 0.23 (2 mm sphere, blue)
SPHERE_TOLERANCE = 0.30


def _mean(renderer_factory, name, width, **settings):
    snap, camera, _ = case_snapshot(name)
    f = renderer_factory(width=width, height=width, pixel_samples=2, **settings).render(
        snap, camera, aovs=("color",))
    return f["color"][..., :3].astype(np.float64).mean(axis=(0, 1))


@pytest.mark.parametrize("material", SLAB_MATERIALS)
def test_surface_colour_matches_the_mitsuba_slab(cached_reference, renderer_factory, material):
    ref, _ = cached_reference(f"slab_{material}")
    want = ref.image.astype(np.float64).mean(axis=(0, 1))
    noise = np.abs(ref.half_a.mean(axis=(0, 1)) - ref.half_b.mean(axis=(0, 1))) / 2 / want
    assert noise.max() < 0.005                             # the reference resolves 0.5%
    got = _mean(renderer_factory, f"slab_{material}", ref.image.shape[1])
    assert np.abs(got / want - 1).max() <= SLAB_TOLERANCE, (material, got, want)
    # the surface term is the same whatever the translucency model (and without one)
    surface = _mean(renderer_factory, f"slab_{material}", ref.image.shape[1],
                    translucency_model="banterle", translucency=False)
    assert np.allclose(surface, got, rtol=1e-4)


def test_front_lit_render_follows_meters_per_unit(cached_reference, renderer_factory):
    """The same sphere (radius 1 unit) at 2 mm, 2 cm and 20 cm: thin parts let light
    through, so the small sphere is darker and redder; ours tracks the path tracer."""
    ours, refs = {}, {}
    for mpu in UNIT_SPHERE_MPU:
        name = f"unit_sphere_{mpu:g}"
        ref, _ = cached_reference(name)
        refs[mpu] = ref.image.astype(np.float64).mean(axis=(0, 1))
        ours[mpu] = _mean(renderer_factory, name, ref.image.shape[1])
        assert np.abs(ours[mpu] / refs[mpu] - 1).max() <= SPHERE_TOLERANCE, (mpu, ours[mpu], refs[mpu])
    small, large = UNIT_SPHERE_MPU[0], UNIT_SPHERE_MPU[-1]
    ref_change, our_change = refs[small] / refs[large], ours[small] / ours[large]
    assert ref_change.max() < 0.95                       # physics: the image does change
    assert np.abs(our_change / ref_change - 1).max() <= SPHERE_TOLERANCE, (our_change, ref_change)
