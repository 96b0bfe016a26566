"""Small prims merged for the light passes (render/batches.py): the same shadow atlas,
capture and image as drawing each prim, a mirrored prim keeping its outward winding."""

import dataclasses

import numpy as np
import pytest
import trimesh

from delegate.bench import scenes as S
from delegate.prims import batches as B
from tests.delegate.translucency.test_planner import spheres


def test_merged_data_is_world_space_with_outward_fronts():
    tm = trimesh.creation.icosphere(subdivisions=1)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    mirror[:3, 3] = (5.0, 0.0, 0.0)
    a = S.triangle_mesh("/a", tm)
    b = dataclasses.replace(S.triangle_mesh("/b", tm), world_from_object=mirror)
    m = B.merged_data("<batch>", [a, b])
    assert len(m.points) == 2 * len(tm.vertices) and len(m.indices) == 2 * len(tm.faces)
    tri = m.points[m.indices.reshape(-1, 3).astype(int)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.where((tri[:, :, 0].mean(axis=1) > 2.5)[:, None], [5.0, 0, 0], [0.0, 0, 0])
    outward = np.einsum("ij,ij->i", n, tri.mean(axis=1) - centre)
    assert (outward > 0).all()                    # the mirrored copy's winding flipped too
    np.testing.assert_allclose(m.points[len(tm.vertices):, 0], 5.0 - tm.vertices[:, 0],
                               atol=1e-6)


@pytest.mark.gl
def test_merged_light_passes_render_what_each_prim_would(renderer_factory, monkeypatch):
    """Nine 6 mm skin balls (two mirrored), back-lit: the frame with the shadow atlas and
    the capture drawn from merged meshes equals the frame drawn prim by prim."""
    centres = [(x, y, 0) for x in (-20, 0, 20) for y in (-20, 0, 20)]
    snap, cam = spheres([3.0] * 9, centres, light_deg=150.0, half_width_mm=30.0)
    meshes = list(snap.meshes)
    for k in (2, 7):
        m = meshes[k].world_from_object @ np.diag([-1.0, 1.0, 1.0, 1.0])
        meshes[k] = dataclasses.replace(meshes[k], world_from_object=m)
    snap = dataclasses.replace(snap, meshes=tuple(meshes))
    aovs = ("color", "translucency")
    merged = renderer_factory(width=64, pixel_samples=1).render(snap, cam, aovs=aovs)
    monkeypatch.setattr(B, "MIN_BATCH", 10 ** 9)
    single = renderer_factory(width=64, pixel_samples=1).render(snap, cam, aovs=aovs)
    assert merged["translucency"][..., :3].max() > 0.01
    for name in aovs:
        np.testing.assert_allclose(merged[name], single[name], atol=2e-5)
