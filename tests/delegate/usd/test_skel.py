"""UsdSkel in the scene delegate: skinned points and normals against OpenUSD's baked
baselines and against ``UsdSkel.BakeSkinning`` run in memory; varying masks.

Errors are measured in world space. Points: max |Δ| over all drawn vertices divided by the
largest side of the reference mesh's world bounding box (must be ≤ 1e-5). Normals: max
|Δ| of unit world normals (≤ 1e-5). Measured: 0 for every mesh at every frame (UsdSkel's
own C++ skinning is called; see delegate/usd/skel.py).
"""

from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from delegate.dirty import Dirty
from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate
from tests.conftest import shared_asset

from .usd_helpers import mesh_of

BAKE_TESTS = "openusd-skel-tests/pxr/usd/usdSkel/testenv/testUsdSkelBakeSkinning"
TIMES = (1.0, 6.0, 13.0, 20.0, 25.0)
REL_TOL = 1e-5


def world(mesh):
    points = mesh.points @ mesh.world_from_object[:3, :3].T + mesh.world_from_object[:3, 3]
    normals = mesh.normals @ np.linalg.inv(mesh.world_from_object[:3, :3])
    return points, normals / np.linalg.norm(normals, axis=1, keepdims=True)


def max_errors(stage, reference, times) -> dict[str, tuple[float, float]]:
    """Per mesh path: (max relative point error, max normal error) over ``times``."""
    ours = UsdSceneDelegate(stage, RenderSettings(strict=False))
    theirs = UsdSceneDelegate(reference, RenderSettings(strict=False))
    errors = {}
    try:
        for t in times:
            snap, ref = ours.sync(t)[0], theirs.sync(t)[0]
            assert {m.prim_path for m in snap.meshes} == {m.prim_path for m in ref.meshes}
            for mesh in snap.meshes:
                (p, n), (rp, rn) = world(mesh), world(mesh_of(ref, mesh.prim_path))
                size = np.ptp(rp, axis=0).max()
                err = (np.abs(p - rp).max() / size, np.abs(n - rn).max())
                old = errors.get(mesh.prim_path, (0.0, 0.0))
                errors[mesh.prim_path] = (max(old[0], err[0]), max(old[1], err[1]))
    finally:
        ours.close()
        theirs.close()
    return errors


def baked_in_memory(stage, times) -> Usd.Stage:
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.TransferContent(stage.GetRootLayer())
    copy = Usd.Stage.Open(layer)
    assert UsdSkel.BakeSkinning(copy.Traverse(), Gf.Interval(min(times), max(times)))
    return copy


@pytest.mark.parametrize("name", ["lbs", "dqs", "blendshapes", "blendshapesWithNormals"])
def test_skinning_matches_baked_baselines(name):
    folder = shared_asset(BAKE_TESTS)
    stage = Usd.Stage.Open(str(folder / f"{name}.usda"))
    baseline = Usd.Stage.Open(str(folder / "baseline" / f"{name}.baked.usda"))
    for reference in (baseline, baked_in_memory(stage, TIMES)):
        errors = max_errors(stage, reference, TIMES)
        assert errors, "no skinned meshes read"
        worst = {path: e for path, e in errors.items() if e[0] > REL_TOL or e[1] > REL_TOL}
        assert worst == {}


def test_dqs_differs_from_lbs():
    """The dqs scene really takes the dual-quaternion path (same rig as lbs)."""
    folder = shared_asset(BAKE_TESTS)
    lbs = Usd.Stage.Open(str(folder / "lbs.usda"))
    dqs = Usd.Stage.Open(str(folder / "dqs.usda"))
    errors = max_errors(dqs, lbs, (15.0,))
    assert errors["/Root/Mesh"][0] > 1e-3


# --- an authored rig: placement, varying masks ------------------------------------------
def bend_rig(stage) -> Usd.Stage:
    """A two-joint chain under a moved SkelRoot and Skeleton, bending over frames 1–3.
    /Root/tube is skinned (its own translate must be ignored), /Root/still is not."""
    stage.SetTimeCodesPerSecond(24)
    root = UsdSkel.Root.Define(stage, "/Root")
    root.AddTranslateOp().Set((0, 0, 3))
    skel = UsdSkel.Skeleton.Define(stage, "/Root/Skel")
    skel.AddTranslateOp().Set((0, 1, 0))
    skel.CreateJointsAttr(["a", "a/b"])
    rest = [Gf.Matrix4d(1), Gf.Matrix4d().SetTranslate((1, 0, 0))]
    skel.CreateBindTransformsAttr([Gf.Matrix4d(1), Gf.Matrix4d().SetTranslate((1, 0, 0))])
    skel.CreateRestTransformsAttr(rest)
    anim = UsdSkel.Animation.Define(stage, "/Root/Skel/Anim")
    anim.CreateJointsAttr(["a", "a/b"])
    anim.CreateTranslationsAttr([Gf.Vec3f(0), Gf.Vec3f(1, 0, 0)])
    anim.CreateScalesAttr([Gf.Vec3h(1, 1, 1)] * 2)
    for t, deg in ((1.0, 0.0), (2.0, 30.0), (3.0, 60.0)):
        bend = Gf.Quatf(Gf.Rotation(Gf.Vec3d(0, 0, 1), deg).GetQuat())
        anim.CreateRotationsAttr().Set([Gf.Quatf(1), bend], t)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    xs = np.linspace(0, 2, 9)
    pts = np.array([(x, y, z) for x in xs for y, z in ((-.2, -.2), (.2, -.2), (.2, .2), (-.2, .2))])
    tube = UsdGeom.Mesh.Define(stage, "/Root/tube")
    tube.AddTranslateOp().Set((5, 0, 0))
    tube.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
    quads = [[4 * i + j, 4 * i + (j + 1) % 4, 4 * (i + 1) + (j + 1) % 4, 4 * (i + 1) + j]
             for i in range(len(xs) - 1) for j in range(4)]
    tube.CreateFaceVertexCountsAttr([4] * len(quads))
    tube.CreateFaceVertexIndicesAttr(np.ravel(quads).tolist())
    binding = UsdSkel.BindingAPI.Apply(tube.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    w_b = np.clip(pts[:, 0] - 0.5, 0, 1)
    binding.CreateJointIndicesPrimvar(False, 2).Set(np.tile([0, 1], len(pts)).tolist())
    binding.CreateJointWeightsPrimvar(False, 2).Set(np.c_[1 - w_b, w_b].ravel().tolist())
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    still = UsdGeom.Mesh.Define(stage, "/Root/still")
    still.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    still.CreateFaceVertexCountsAttr([3])
    still.CreateFaceVertexIndicesAttr([0, 1, 2])
    return stage


def test_authored_rig_matches_bake_skinning_in_world_space(stage):
    rig = bend_rig(stage)
    errors = max_errors(rig, baked_in_memory(rig, (1.0, 3.0)), (1.0, 2.0, 3.0))
    assert errors["/Root/tube"][0] <= REL_TOL and errors["/Root/tube"][1] <= REL_TOL
    snap = UsdSceneDelegate(rig, RenderSettings(strict=True)).sync(1.0)[0]
    tube = mesh_of(snap, "/Root/tube")
    # Skeleton space → world through the Skeleton (0,1,0) and SkelRoot (0,0,3), not the
    # tube's own (5,0,0).
    assert np.allclose(tube.world_from_object[:3, 3], [0, 1, 3])
    assert np.allclose(tube.points.min(axis=0), [0, -0.2, -0.2], atol=1e-6)


def test_skinned_mesh_dirty_each_new_time_static_mesh_clean(stage):
    delegate = UsdSceneDelegate(bend_rig(stage), RenderSettings(strict=True))
    snap1, dirty = delegate.sync(1.0)
    assert dirty.keys() == {"/Root/tube", "/Root/still"}
    heights = [mesh_of(snap1, "/Root/tube").points[:, 1].max()]
    for t in (2.0, 2.5, 3.0):
        snap, dirty = delegate.sync(t)
        assert dirty == {"/Root/tube": Dirty.POINTS | Dirty.NORMALS}
        assert mesh_of(snap, "/Root/still") is mesh_of(snap1, "/Root/still")
        heights.append(mesh_of(snap, "/Root/tube").points[:, 1].max())
    assert np.all(np.diff(heights) > 0)            # the chain bends upwards
    assert delegate.sync(3.0)[1] == {}
    delegate.close()


def test_skel_prims_are_not_reported_unsupported(stage, caplog):
    with caplog.at_level("WARNING", "hdjade.usd"):
        UsdSceneDelegate(bend_rig(stage), RenderSettings(strict=True)).sync(1.0)
    assert not [r for r in caplog.records if "not supported" in r.getMessage()]


def test_in_memory_animation_edit_dirties_only_the_skinned_mesh(stage):
    rig = bend_rig(stage)
    delegate = UsdSceneDelegate(rig, RenderSettings(strict=True))
    before = mesh_of(delegate.sync(2.0)[0], "/Root/tube")
    flat = Gf.Quatf(1)
    rig.GetPrimAtPath("/Root/Skel/Anim").GetAttribute("rotations").Set([flat, flat], 2.0)
    snap, dirty = delegate.sync(2.0)
    assert dirty == {"/Root/tube": Dirty.POINTS | Dirty.NORMALS}
    after = mesh_of(snap, "/Root/tube")
    # Straightened: back to the rest tube (|y| ≤ 0.2) from a bent one.
    assert np.abs(after.points[:, 1]).max() <= 0.2 + 1e-6 < np.abs(before.points[:, 1]).max()
    delegate.close()


def reordered_rig(stage, interpolation: str) -> Usd.Stage:
    """bend_rig with the tube's own ``skel:joints`` order (reversed: a/b, a) and authored
    normals: the case that once crashed in AnimMapper.RemapTransforms."""
    rig = bend_rig(stage)
    tube = UsdGeom.Mesh(rig.GetPrimAtPath("/Root/tube"))
    binding = UsdSkel.BindingAPI(tube.GetPrim())
    binding.CreateJointsAttr(["a/b", "a"])
    indices = np.asarray(binding.GetJointIndicesPrimvar().Get()).reshape(-1, 2)[:, ::-1]
    binding.GetJointIndicesPrimvar().Set(indices.ravel().tolist())
    pts = np.asarray(tube.GetPointsAttr().Get(), np.float64)
    radial = pts * [0, 1, 1]
    normals = radial / np.linalg.norm(radial, axis=1, keepdims=True)
    if interpolation == UsdGeom.Tokens.faceVarying:
        normals = normals[np.asarray(tube.GetFaceVertexIndicesAttr().Get())]
    tube.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(normals.astype(np.float32)))
    tube.SetNormalsInterpolation(interpolation)
    return rig


@pytest.mark.parametrize("interpolation", ["vertex", "faceVarying"])
def test_mesh_joint_order_with_normals_matches_bake_skinning(stage, interpolation):
    rig = reordered_rig(stage, interpolation)
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(rig.GetPrimAtPath("/Root")), Usd.PrimDefaultPredicate)
    query = cache.GetSkinningQuery(rig.GetPrimAtPath("/Root/tube"))
    assert not query.GetJointMapper().IsIdentity()
    errors = max_errors(rig, baked_in_memory(rig, (1.0, 3.0)), (1.0, 2.0, 3.0))
    assert errors["/Root/tube"][0] <= REL_TOL and errors["/Root/tube"][1] <= REL_TOL
    # the reorder matters: the same rig read without remapping would bend the base
    snap = UsdSceneDelegate(rig, RenderSettings(strict=True)).sync(3.0)[0]
    tube = mesh_of(snap, "/Root/tube")
    base = tube.points[np.argmin(tube.points[:, 0])]
    assert abs(base[1]) <= 0.2 + 1e-6          # joint a (the root) does not rotate


# --- skinned topology cached across frames ----------------------------------------------
JADE_BEND = Path(__file__).resolve().parents[3] / "scenes" / "jade_bend.usda"
CACHE_FRAMES = (1.0, 5.0, 9.0, 13.0)


def test_skinned_topology_is_read_once_and_arrays_equal_uncached():
    """Frames 2..N read only points and normals (counters); every array equals a fresh
    delegate's full read of the same frame."""
    stage = Usd.Stage.Open(str(JADE_BEND))
    path = "/World/jade_bend/capsule"
    cached = UsdSceneDelegate(stage, RenderSettings(strict=True))
    try:
        for i, t in enumerate(CACHE_FRAMES):
            mesh = mesh_of(cached.sync(t)[0], path)
            assert cached.mesh_read_counts(path).get("topology") == 1
            assert cached.mesh_read_counts(path).get("points", 0) == i
            fresh = UsdSceneDelegate(stage, RenderSettings(strict=True))
            ref = mesh_of(fresh.sync(t)[0], path)
            fresh.close()
            for name in ("points", "normals", "indices", "colors", "opacity", "face_ids"):
                assert np.array_equal(getattr(mesh, name), getattr(ref, name)), (t, name)
        assert cached.mesh_read_counts(path) == {"topology": 1, "points": len(CACHE_FRAMES) - 1}
    finally:
        cached.close()


def test_skinned_topology_cache_images_equal_uncached(ctx):
    from delegate.api import StageRenderer
    # the model's passes, not the plan (whose hysteresis follows the frames a renderer saw)
    small = {"width": 32, "shadow_map_size": 128, "cube_face_size": 8, "pixel_samples": 1,
                 "quality": "final"}
    with StageRenderer(str(JADE_BEND), ctx=ctx, **small) as warm:
        frames = [warm.render(t).aovs["color"] for t in CACHE_FRAMES]
    for t, image in zip(CACHE_FRAMES, frames):
        with StageRenderer(str(JADE_BEND), ctx=ctx, **small) as cold:
            assert np.array_equal(image, cold.render(t).aovs["color"]), t
    assert np.abs(frames[0] - frames[2]).max() > 0.05       # the capsule really moved
