"""The committed slab and unit-sphere references (delegate/bench/reference_cases.py): their
scenes are what the constants say, and the EXRs load without rendering and are quiet."""

import numpy as np
import pytest

from delegate.bench import reference_cases as C
from delegate.reference.render import MissingReference

from ...conftest import REPO

REFERENCE_DIR = REPO / "scenes" / "reference"
NOISE_BOUND = 1e-2          # per-pixel relMSE of the reference against the truth (estimated)
NEW_CASES = [f"slab_{m}" for m in C.SLAB_MATERIALS] + \
    [f"unit_sphere_{mpu:g}" for mpu in C.UNIT_SPHERE_MPU]


def committed(name):
    try:
        return C.reference_for(name, REFERENCE_DIR, allow_render=False)[0]
    except MissingReference as e:
        pytest.fail(f"{name}: {e}")


@pytest.mark.parametrize("name", NEW_CASES)
def test_committed_reference_loads_and_is_quiet(name):
    ref = committed(name)
    width, spp = C.REFERENCE_CASES[name]
    assert ref.image.shape == (width, width, 3) and ref.spp == spp
    assert ref.noise_relmse < NOISE_BOUND
    assert (ref.path.stat().st_size) < 100_000     # committed: small


@pytest.mark.parametrize("material", C.SLAB_MATERIALS)
def test_slab_geometry_and_full_coverage(material):
    snap, camera, light = C.slab_snapshot(material)
    assert snap.meters_per_unit == C.SLAB_METERS_PER_UNIT
    normal = np.array([0.0, 1.0, 0.0])
    assert np.degrees(np.arccos(light.to_light @ normal)) == pytest.approx(C.SLAB_LIGHT_DEG)
    to_camera = camera.world_from_camera[:3, 2]
    assert np.degrees(np.arccos(to_camera @ normal)) == pytest.approx(C.SLAB_VIEW_DEG)
    assert light.to_light[0] > 0 > to_camera[0]     # either side of the normal
    mesh = snap.meshes[0]
    top = np.all(np.abs(mesh.points[mesh.indices][..., 1]) < 1e-9, axis=1)   # faces at y = 0
    assert top.sum() == 2
    np.testing.assert_allclose(mesh.normals[mesh.indices[top]].reshape(-1, 3),
                               np.tile(normal, (6, 1)), atol=1e-6)          # flat: +Y
    trans = snap.material_of(mesh).translucent
    assert trans.mm_per_unit == pytest.approx(C.SLAB_METERS_PER_UNIT * 1000.0)
    # optically infinite: ≥ 20 mean free paths and ≥ 5 diffusion lengths through the
    # depth (100 mm) in every channel
    s, a = np.asarray(trans.sigma_s), np.asarray(trans.sigma_a)
    depth_mm = C.SLAB_SIZE_M[1] * 1000.0
    assert min(s + a) * depth_mm > 20
    assert min(np.sqrt(3 * a * (s + a))) * depth_mm > 5
    assert committed(f"slab_{material}").image.min() > 0      # every pixel sees the top face


def test_unit_sphere_reference_changes_with_meters_per_unit():
    """The 2 mm sphere lets most light through (darker front-lit); 2 cm and 20 cm are
    near the semi-infinite answer and close to each other."""
    means = {mpu: committed(f"unit_sphere_{mpu:g}").image.mean() for mpu in C.UNIT_SPHERE_MPU}
    assert means[0.001] < 0.6 * means[0.01]
    assert means[0.1] == pytest.approx(means[0.01], rel=0.15)
    for mpu in C.UNIT_SPHERE_MPU:
        snap, _, _ = C.unit_sphere_snapshot(mpu)
        assert snap.meters_per_unit == pytest.approx(mpu)
