"""Native instancing and PointInstancers: one MeshData per prototype mesh, drawn as GPU
instances from one buffer upload; matrices equal USD's own computations."""

import numpy as np
from pxr import Gf, Usd, UsdGeom

from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate

from ..render.usd_scenes import render

SETTINGS = RenderSettings(width=96, height=96, pixel_samples=1, shadow_map_size=256)


def _camera(stage):
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(240.0)      # 24 units over 96 px: 4 px per unit, so
    cam.CreateVerticalApertureAttr(240.0)        # integer-unit edges fall on pixel edges
    UsdGeom.XformCommonAPI(cam).SetTranslate((0, 0, 20))


def instanced_stage(n):
    stage = Usd.Stage.CreateInMemory()
    stage.CreateClassPrim("/Src")                  # a class: not drawn itself
    UsdGeom.Cube.Define(stage, "/Src/cube").CreateSizeAttr(2.0)
    for i in range(n):
        prim = UsdGeom.Xform.Define(stage, f"/World/inst{i}").GetPrim()
        prim.GetReferences().AddInternalReference("/Src")
        prim.SetInstanceable(True)
        UsdGeom.XformCommonAPI(prim).SetTranslate((-8 + 5 * i, 0, 0))
    _camera(stage)
    return stage


def test_native_instances_share_one_meshdata_and_one_upload(ctx):
    one = render(instanced_stage(1), SETTINGS, ctx=ctx, aovs=("color",))
    four_stage = instanced_stage(4)
    delegate = UsdSceneDelegate(four_stage, SETTINGS)
    snapshot, _ = delegate.sync(0.0)
    delegate.close()
    (mesh,) = snapshot.meshes
    assert mesh.instance_count == 4
    np.testing.assert_array_equal(mesh.world_from_object, np.eye(4))
    for i, m in enumerate(mesh.instance_transforms):
        want = np.array(UsdGeom.Xformable(four_stage.GetPrimAtPath(f"/World/inst{i}"))
                        .ComputeLocalToWorldTransform(0)).T
        np.testing.assert_allclose(m, want)
    four = render(four_stage, SETTINGS, ctx=ctx, aovs=("color",))
    assert four.stats["synced_prims"] == one.stats["synced_prims"] == 1
    assert four.stats["uploads"] == one.stats["uploads"]      # same buffers, 4× the instances
    def cover(f):
        return float((f.aovs["color"][..., 3] > 0.5).sum())
    assert cover(four) == 4 * cover(one)


def test_point_instancer_matches_compute_instance_transforms(ctx):
    stage = Usd.Stage.CreateInMemory()
    pi = UsdGeom.PointInstancer.Define(stage, "/World/pi")
    UsdGeom.XformCommonAPI(pi).SetTranslate((0, 1, 0))
    cube = UsdGeom.Cube.Define(stage, "/World/pi/protos/cube")
    sphere = UsdGeom.Sphere.Define(stage, "/World/pi/protos/ball")
    UsdGeom.XformCommonAPI(sphere).SetScale((0.5, 0.5, 0.5))
    pi.CreatePrototypesRel().SetTargets([cube.GetPath(), sphere.GetPath()])
    pi.CreateProtoIndicesAttr([0, 1, 0, 1, 0])
    pi.CreatePositionsAttr([(-6, 0, 0), (-3, 0, 0), (0, 0, 0), (3, 0, 0), (6, 0, 0)])
    pi.CreateOrientationsAttr([Gf.Quath(1, 0, 0, 0), Gf.Quath(0.7071, 0, 0.7071, 0),
                               Gf.Quath(1, 0, 0, 0), Gf.Quath(1, 0, 0, 0), Gf.Quath(0, 0, 0, 1)])
    pi.CreateScalesAttr([(1, 1, 1), (2, 2, 2), (1, 1, 1), (1, 1, 1), (1, 2, 1)])
    pi.CreateIdsAttr([10, 11, 12, 13, 14])
    pi.CreateInvisibleIdsAttr([12])
    _camera(stage)
    delegate = UsdSceneDelegate(stage, SETTINGS)
    snapshot, _ = delegate.sync(0.0)
    delegate.close()
    by_path = {m.prim_path: m for m in snapshot.meshes}
    assert set(by_path) == {"/World/pi/protos/cube", "/World/pi/protos/ball"}
    xforms = [np.array(m).T for m in pi.ComputeInstanceTransformsAtTime(0, 0)]  # mask applied
    world = np.array(pi.ComputeLocalToWorldTransform(0)).T
    # visible instances in order: 0 (cube), 1 (ball), 3 (ball), 4 (cube)
    want = {"/World/pi/protos/cube": [xforms[0], xforms[3]],
            "/World/pi/protos/ball": [xforms[1], xforms[2]]}
    for path, mats in want.items():
        proto = stage.GetPrimAtPath(path)
        root_local = np.array(UsdGeom.Xformable(proto).GetLocalTransformation(0)).T
        # ComputeInstanceTransformsAtTime includes the prototype root's own xform
        np.testing.assert_allclose(by_path[path].instance_transforms,
                                   [world @ m for m in mats], atol=1e-6)
        assert root_local.shape == (4, 4)
    frame = render(stage, SETTINGS, ctx=ctx)
    assert frame.stats["synced_prims"] == 2
    assert (frame.aovs["color"][..., 3] > 0.5).mean() > 0.01


def test_nested_point_instancer_multiplies_through():
    stage = Usd.Stage.CreateInMemory()
    outer = UsdGeom.PointInstancer.Define(stage, "/World/outer")
    inner = UsdGeom.PointInstancer.Define(stage, "/World/outer/protos/inner")
    cube = UsdGeom.Cube.Define(stage, "/World/outer/protos/inner/protos/cube")
    inner.CreatePrototypesRel().SetTargets([cube.GetPath()])
    inner.CreateProtoIndicesAttr([0, 0])
    inner.CreatePositionsAttr([(0, 0, 0), (0, 2, 0)])
    outer.CreatePrototypesRel().SetTargets([inner.GetPath()])
    outer.CreateProtoIndicesAttr([0, 0, 0])
    outer.CreatePositionsAttr([(0, 0, 0), (5, 0, 0), (10, 0, 0)])
    delegate = UsdSceneDelegate(stage, SETTINGS)
    snapshot, _ = delegate.sync(0.0)
    delegate.close()
    (mesh,) = snapshot.meshes
    origins = sorted(tuple(m[:3, 3]) for m in mesh.instance_transforms)
    assert origins == sorted((x, y, 0.0) for x in (0.0, 5.0, 10.0) for y in (0.0, 2.0))
