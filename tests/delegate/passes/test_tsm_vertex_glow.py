"""The tsm glow gathered at the vertices (passes/tsm_vertex_glow.py): the same image as the
per-sample walk where the mesh resolves the diffusion length, the walk kept where it does
not, and the vertex pass run only when the light (or the mesh) changed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from delegate.geometry.measure import mean_edge, vertex_areas
from delegate.shading.medium import medium_albedo
from delegate.snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from delegate.translucency.vertex_rule import dense_enough
from tests.delegate.render.snapshots import (
    distant_light,
    ortho_camera,
    snapshot,
    sphere,
)

# the translucency model's own passes, not the per-prim plan (tests/delegate/translucency)
RENDER_DEFAULTS = {"quality": "final"}

pytestmark = pytest.mark.gl
AOVS = ("color", "translucency")


def _scene(subdivisions, to_light=(0.3, 0.4, -1.0), *more_lights):
    # skin1 per mm at 10 mm per unit: σ_tr,min ≈ 2.7 per unit, a glow length of 0.37
    mat = MaterialData("/Looks/skin", PreviewSurfaceData(), TranslucentData(
        (0.74, 0.88, 1.01), (0.032, 0.17, 0.48), 1.3, mm_per_unit=10.0))
    lights = [distant_light(np.asarray(d) / np.linalg.norm(d), 2.5, path=f"/light{k}")
              for k, d in enumerate((to_light, *more_lights))]
    return snapshot([sphere(radius=1.0, subdivisions=subdivisions, material="/Looks/skin")],
                    lights, [mat])


def _frame(renderer_factory, snap, mode):
    r = renderer_factory(width=96, pixel_samples=2, tsm_vertex_glow=mode)
    return r, r.render(snap, ortho_camera([0, 0, 5], [0, 0, 0]), aovs=AOVS)


@pytest.mark.parametrize("lights", [1, 2])
def test_vertex_glow_equals_the_per_sample_walk_on_a_dense_sphere(renderer_factory, lights):
    snap = _scene(5, (0.3, 0.4, -1.0), *([(-0.6, -0.2, -1.0)] if lights == 2 else []))
    _r, at_vertices = _frame(renderer_factory, snap, "auto")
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


def _pair(sub=4):
    """Two skin spheres side by side, lit from above: their lower halves glow at each
    other across the gap."""
    mat = MaterialData("/Looks/skin", PreviewSurfaceData(), TranslucentData(
        (0.74, 0.88, 1.01), (0.032, 0.17, 0.48), 1.3, mm_per_unit=10.0))
    meshes = [sphere(f"/World/s{i}", radius=1.0, centre=(x, 0, 0), subdivisions=sub,
                     material="/Looks/skin") for i, x in enumerate((-1.25, 1.25))]
    return snapshot(meshes, [distant_light(np.array([0.0, 1.0, 0.0]), 2.5)], [mat])


def _vertex_glow(renderer_factory, snap, bounce: bool):
    r = renderer_factory(width=48, pixel_samples=2, tsm_glow_bounce=bounce)
    r.render(snap, ortho_camera([0, 0, 6], [0, 0, 0], aperture=(6.0, 6.0)), aovs=AOVS)
    return [r.tsm_vertex_glow.read(m.prim_path) for m in snap.meshes]


def test_the_glow_bounce_is_what_the_glowing_halves_send_across_the_gap(renderer_factory):
    """The GPU's second bounce (far-side splat capture, exact-subtraction mip walk) against
    a brute-force sum over every emitting vertex of the other sphere (P·cos·cos/(πd²), no
    visibility) on the facing side; nothing on a lone sphere (convex: no surface faces
    another)."""
    snap = _pair()
    off = _vertex_glow(renderer_factory, snap, False)
    on = _vertex_glow(renderer_factory, snap, True)
    alone = replace(snap, meshes=snap.meshes[:1])
    a_off, a_on = (_vertex_glow(renderer_factory, alone, b)[0] for b in (False, True))
    np.testing.assert_allclose(a_on[1], a_off[1], atol=1e-6 * a_off[0].max())
    t = snap.materials["/Looks/skin"].translucent
    albedo = medium_albedo(t.sigma_s_scene, t.sigma_a_scene)
    mesh_a, mesh_b = snap.meshes
    pa = mesh_a.points + mesh_a.world_from_object[:3, 3]
    pb = mesh_b.points + mesh_b.world_from_object[:3, 3]
    na, nb = mesh_a.normals, mesh_b.normals
    m_b, b_b = off[1]
    emitting = nb[:, 1] < 0                                  # facing away from the light
    power = (m_b + b_b * albedo) * vertex_areas(mesh_b.points, mesh_b.indices,
                                                np.eye(4))[:, None]
    d = pa[:, None] - pb[None, emitting]
    d2 = (d ** 2).sum(-1)
    form = np.clip((nb[None, emitting] * d).sum(-1), 0, None) * \
        np.clip(-(na[:, None] * d).sum(-1), 0, None) / (np.pi * d2 ** 2)
    expect = form @ power[emitting]
    gpu = on[0][1] - off[0][1]
    facing = (na[:, 0] > 0.5) & (na[:, 1] < 0.3)             # sphere A's side towards B
    ratio = gpu[facing].sum(0) / expect[facing].sum(0)
    print("glow bounce GPU / brute force", ratio)
    assert np.all((ratio > 0.8) & (ratio < 1.25)), ratio
    assert gpu[na[:, 0] < -0.5].sum() < 0.05 * gpu[facing].sum()   # the far side: ~none


def test_glow_bounce_twin_equals_brute_force_on_a_splatted_emitter_set():
    """The numpy twin of the exact-subtraction walk against the brute-force sum over a
    sparse splat of emitters (a glowing floor under a ceiling point)."""
    from delegate.shading import tsm as T
    rng = np.random.default_rng(3)
    size, texel = 128, 0.05
    pe = np.c_[rng.uniform(1.0, 5.0, 400), np.zeros(400), rng.uniform(1.0, 5.0, 400)]
    ne = np.tile([0.0, 1.0, 0.0], (400, 1))                   # a floor glowing upwards
    pw = rng.uniform(0.5, 1.5, (400, 3))
    pos, power, nrm = (np.zeros((size, size, 4)) for _ in range(3))
    for x, n, p in zip(pe, ne, pw):
        i, j = int(x[0] / texel), int(x[2] / texel)
        w = p.mean()
        pos[j, i] += [*(w * x), w]
        power[j, i, :3] += p
        nrm[j, i, :3] += w * n
    chains = [T.mip_chain(a, pos, 7) for a in (pos, power, nrm)]
    pc, wc, nc = ([c[0] for c in ch] for ch in chains)
    x, n = np.array([3.0, 1.0, 3.0]), np.array([0.0, -1.0, 0.0])   # a ceiling point
    got = T.glow_bounce(np.array([x[0], x[2]]) / texel, x, n, pc, wc, nc, 7, texel)
    d = x - pe
    d2 = (d ** 2).sum(-1)
    expect = (np.clip((ne * d).sum(-1), 0, None) * np.clip(-(d @ n), 0, None)
              / (np.pi * d2 ** 2)) @ pw
    np.testing.assert_allclose(got, expect, rtol=0.05)


def test_convexity_decides_whether_a_lone_prims_glow_can_bounce():
    """A lone convex prim skips the glow bounce (nothing of it faces another part)."""
    import trimesh

    from delegate.geometry.measure import is_convex
    for mesh in (trimesh.creation.icosphere(4), trimesh.creation.box((1, 2, 3)),
                 trimesh.creation.capsule()):
        assert is_convex(mesh.vertices, mesh.faces)
    torus = trimesh.creation.torus(1.0, 0.3)
    dented = trimesh.creation.icosphere(3)
    v = dented.vertices.copy()
    v[np.abs(v[:, 2]) > 0.9] *= 0.5                         # both poles pushed in
    for v_, f in ((torus.vertices, torus.faces), (v, dented.faces)):
        assert not is_convex(v_, f)


@pytest.mark.parametrize("bounce", [False, True])
def test_small_prims_gathered_as_one_batch_equal_one_by_one(renderer_factory, monkeypatch,
                                                            bounce):
    """Small prims of one material run one dispatch per slot (and one splat draw): their
    glow (and its bounce) equals the per-prim dispatches' within float rounding."""
    import delegate.passes.tsm_vertex_glow as V
    snap = _pair(3)
    batched = _vertex_glow(renderer_factory, snap, bounce)
    monkeypatch.setattr(V, "BATCH_VERTICES", 0)
    single = _vertex_glow(renderer_factory, snap, bounce)
    for (m1, b1), (m2, b2) in zip(batched, single):
        scale = float(np.abs(m2).max())
        np.testing.assert_allclose(m1, m2, atol=1e-5 * scale)
        np.testing.assert_allclose(b1, b2, atol=1e-5 * scale)
    assert np.abs(batched[0][1]).max() > 0 if bounce else True


def test_moving_one_prim_regathers_every_prim_its_bounce_reaches(renderer_factory):
    """After one of two glowing spheres moves, the warm renderer's glow of both (each one's
    bounce comes from the other) equals a fresh renderer's: nothing of the old bounce is
    kept or added twice."""
    cam = ortho_camera([0, 0, 6], [0, 0, 0], aperture=(6.0, 6.0))
    snap = _pair(3)
    warm = renderer_factory(width=48, pixel_samples=2)
    warm.render(snap, cam, aovs=AOVS)
    moved = snap.meshes[1]
    m = moved.world_from_object.copy()
    m[:3, 3] += (0.3, 0.0, 0.0)
    snap2 = replace(snap, meshes=(snap.meshes[0], replace(moved, world_from_object=m)))
    warm.render(snap2, cam, aovs=AOVS)
    fresh = renderer_factory(width=48, pixel_samples=2)
    fresh.render(snap2, cam, aovs=AOVS)
    for path in ("/World/s0", "/World/s1"):
        (mw, bw), (mf, bf) = warm.tsm_vertex_glow.read(path), fresh.tsm_vertex_glow.read(path)
        scale = float(np.abs(mf).max())
        np.testing.assert_allclose(mw, mf, atol=1e-5 * scale)
        np.testing.assert_allclose(bw, bf, atol=1e-5 * scale)
