"""The tsm glow gathered at the vertices (passes/tsm_vertex_glow.py): the same image as the
per-sample walk where the mesh resolves the diffusion length, the walk kept where it does
not, and the vertex pass run only when the light (or the mesh) changed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from delegate.passes.tsm_vertex_glow import dense_enough, mean_edge
from delegate.snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from tests.delegate.render.snapshots import distant_light, ortho_camera, snapshot, sphere

pytestmark = pytest.mark.gl
AOVS = ("color", "translucency")


def _scene(subdivisions, to_light=(0.3, 0.4, -1.0)):
    # skin1 per mm at 10 mm per unit: σ_tr,min ≈ 2.7 per unit, a glow length of 0.37
    mat = MaterialData("/Looks/skin", PreviewSurfaceData(), TranslucentData(
        (0.74, 0.88, 1.01), (0.032, 0.17, 0.48), 1.3, mm_per_unit=10.0))
    return snapshot([sphere(radius=1.0, subdivisions=subdivisions, material="/Looks/skin")],
                    [distant_light(np.asarray(to_light) / np.linalg.norm(to_light), 2.5)], [mat])


def _frame(renderer_factory, snap, mode):
    r = renderer_factory(width=96, pixel_samples=2, tsm_vertex_glow=mode)
    return r, r.render(snap, ortho_camera([0, 0, 5], [0, 0, 0]), aovs=AOVS)


def test_vertex_glow_equals_the_per_sample_walk_on_a_dense_sphere(renderer_factory):
    snap = _scene(5)
    r, at_vertices = _frame(renderer_factory, snap, "auto")
    _, walked = _frame(renderer_factory, snap, "off")
    assert at_vertices.stats["passes"].get("tsm_vertex_glow") == 1
    assert "tsm_vertex_glow" not in walked.stats["passes"]
    a, b = at_vertices["translucency"][..., :3], walked["translucency"][..., :3]
    assert b.sum() > 0
    np.testing.assert_allclose(a.sum(axis=(0, 1)), b.sum(axis=(0, 1)), rtol=0.03)
    big = b.sum(-1) > 0.1 * b.sum(-1).max()
    assert np.median(np.abs(a - b).sum(-1)[big] / b.sum(-1)[big]) < 0.05
    ca, cb = at_vertices["color"][..., :3], walked["color"][..., :3]
    assert np.mean((ca - cb) ** 2 / (cb ** 2 + 1e-2)) < 1e-3


def test_a_coarse_mesh_keeps_the_walk(renderer_factory):
    snap = _scene(1)                    # 42 vertices: edges ≈ 0.6, longer than the glow
    mesh = snap.meshes[0]
    t = snap.materials["/Looks/skin"].translucent
    assert not dense_enough(mean_edge(mesh.points, mesh.indices, mesh.world_from_object),
                            t.sigma_s_scene, t.sigma_a_scene)
    _, auto = _frame(renderer_factory, snap, "auto")
    _, off = _frame(renderer_factory, snap, "off")
    assert "tsm_vertex_glow" not in auto.stats["passes"]
    np.testing.assert_array_equal(auto["color"], off["color"])


def test_the_vertex_pass_runs_when_the_light_moves_and_not_when_it_stays(renderer_factory):
    snap = _scene(5)
    r = renderer_factory(width=48, pixel_samples=2)
    cam = ortho_camera([0, 0, 5], [0, 0, 0])
    first = r.render(snap, cam, aovs=AOVS)
    still = r.render(snap, cam, aovs=AOVS)
    moved = r.render(replace(snap, lights=(distant_light(
        np.array([0.35, 0.4, -1.0]) / np.linalg.norm([0.35, 0.4, -1.0]), 2.5),)), cam, aovs=AOVS)
    assert first.stats["passes"].get("tsm_vertex_glow") == 1
    assert "tsm_vertex_glow" not in still.stats["passes"]
    np.testing.assert_array_equal(first["color"], still["color"])
    assert moved.stats["passes"].get("tsm_vertex_glow") == 1
    assert not np.array_equal(first["translucency"], moved["translucency"])
