"""Scene delegate: hierarchy, visibility, purpose, unsupported types, varying masks,
notice-driven dirty bits."""

import logging

import numpy as np
from pxr import Gf, Sdf, UsdGeom, UsdLux

from delegate.dirty import Dirty
from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate

from .usd_helpers import bind, mesh_of, preview_material, quad, snapshot


def test_xform_hierarchy_and_reset_xform_stack(stage):
    a = UsdGeom.Xform.Define(stage, "/A")
    a.AddTranslateOp().Set((1, 2, 3))
    a.AddRotateZOp().Set(90)
    b = UsdGeom.Xform.Define(stage, "/A/B")
    b.AddScaleOp().Set((2, 2, 2))
    quad(stage, "/A/B/q")
    r = UsdGeom.Xform.Define(stage, "/A/B/R")
    r.SetResetXformStack(True)
    r.AddTranslateOp().Set((0, 0, 5))
    quad(stage, "/A/B/R/q")
    snap = snapshot(stage, strict=True)
    expect = (UsdGeom.Xformable(stage.GetPrimAtPath("/A/B/q"))
              .ComputeLocalToWorldTransform(0))
    m = mesh_of(snap, "/A/B/q").world_from_object
    assert np.allclose(m, np.array(expect).T)
    assert np.allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1])         # (1,0,0)·2 → rotZ 90 → +t
    reset = mesh_of(snap, "/A/B/R/q").world_from_object
    assert np.allclose(reset, np.array(Gf.Matrix4d().SetTranslate((0, 0, 5))).T)


def test_visibility_and_purpose(stage):
    UsdGeom.Xform.Define(stage, "/hidden").MakeInvisible()
    quad(stage, "/hidden/q")
    quad(stage, "/guide").CreatePurposeAttr(UsdGeom.Tokens.guide)
    quad(stage, "/proxy").CreatePurposeAttr(UsdGeom.Tokens.proxy)
    quad(stage, "/render").CreatePurposeAttr(UsdGeom.Tokens.render)
    quad(stage, "/plain")
    snap = snapshot(stage, strict=True, purposes=("default", "render"))
    assert {m.prim_path for m in snap.meshes} == {"/hidden/q", "/render", "/plain"}
    assert not mesh_of(snap, "/hidden/q").visible and mesh_of(snap, "/plain").visible
    snap = snapshot(stage, strict=True, purposes=("default", "proxy"))
    assert {m.prim_path for m in snap.meshes} == {"/hidden/q", "/proxy", "/plain"}


def test_inactive_and_unsupported_prims(stage, caplog):
    quad(stage, "/off").GetPrim().SetActive(False)
    UsdGeom.BasisCurves.Define(stage, "/curves")
    UsdGeom.Points.Define(stage, "/pts")
    quad(stage, "/on")
    with caplog.at_level(logging.WARNING, "hdjade.usd"):
        delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
        snap, _ = delegate.sync(0.0)
        delegate.sync(1.0)
        delegate.close()
    assert [m.prim_path for m in snap.meshes] == ["/on"]
    msgs = [r.getMessage() for r in caplog.records]
    assert sum("/curves" in m for m in msgs) == 1 and sum("/pts" in m for m in msgs) == 1


def test_stage_units_in_snapshot(stage):
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    snap = snapshot(stage)
    assert snap.up_axis == "Z" and snap.meters_per_unit == 1.0


def animated_scene(stage):
    mover = UsdGeom.Xform.Define(stage, "/mover")
    op = mover.AddTranslateOp()
    op.Set((0, 0, 0), 1.0)
    op.Set((10, 0, 0), 2.0)
    quad(stage, "/mover/q")
    quad(stage, "/static")
    light = UsdLux.SphereLight.Define(stage, "/light")
    light.CreateTreatAsPointAttr(True)
    light.CreateIntensityAttr().Set(1.0, 1.0)
    light.GetIntensityAttr().Set(3.0, 2.0)
    return stage


def test_varying_mask_dirties_only_the_animated_prims(stage):
    delegate = UsdSceneDelegate(animated_scene(stage), RenderSettings(strict=True))
    snap1, dirty1 = delegate.sync(1.0)
    assert set(dirty1) == {"/mover/q", "/static", "/light"}
    assert all(bits & Dirty.ADDED and not bits & Dirty.REMOVED for bits in dirty1.values())
    snap2, dirty2 = delegate.sync(2.0)
    assert dirty2 == {"/mover/q": Dirty.TRANSFORM, "/light": Dirty.PARAMS}
    assert mesh_of(snap2, "/static") is mesh_of(snap1, "/static")
    moved, before = mesh_of(snap2, "/mover/q"), mesh_of(snap1, "/mover/q")
    assert moved is not before and moved.points is before.points      # arrays reused
    assert np.allclose(moved.world_from_object[:3, 3], [10, 0, 0])
    assert snap2.lights[0].intensity == (3.0, 3.0, 3.0)
    snap3, dirty3 = delegate.sync(2.0)                                  # same time: nothing
    assert dirty3 == {} and mesh_of(snap3, "/mover/q") is moved
    delegate.close()


def test_notice_edits_dirty_only_the_edited_prim(stage):
    quad(stage, "/a")
    quad(stage, "/b")
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    snap1, _ = delegate.sync(0.0)
    stage.GetPrimAtPath("/a").GetAttribute("points").Set(
        [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)])
    snap2, dirty = delegate.sync(0.0)
    assert set(dirty) == {"/a"} and dirty["/a"] & Dirty.POINTS
    assert mesh_of(snap2, "/b") is mesh_of(snap1, "/b")
    assert mesh_of(snap2, "/a").points.max() == 2.0
    UsdGeom.Imageable(stage.GetPrimAtPath("/b")).MakeInvisible()
    snap3, dirty = delegate.sync(0.0)
    assert dirty == {"/b": Dirty.VISIBILITY} and not mesh_of(snap3, "/b").visible
    delegate.close()


def test_material_input_edit_dirties_only_that_material(stage):
    material = preview_material(stage, "/Looks/red", diffuseColor=(
        Sdf.ValueTypeNames.Color3f, (1, 0, 0)))
    other = preview_material(stage, "/Looks/blue", diffuseColor=(
        Sdf.ValueTypeNames.Color3f, (0, 0, 1)))
    bind(quad(stage, "/a").GetPrim(), material)
    bind(quad(stage, "/b").GetPrim(), other)
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    snap1, _ = delegate.sync(0.0)
    stage.GetPrimAtPath("/Looks/red/Preview").GetAttribute("inputs:diffuseColor").Set((0, 1, 0))
    snap2, dirty = delegate.sync(0.0)
    assert dirty == {"/Looks/red": Dirty.PARAMS}
    assert snap2.materials["/Looks/red"].surface.diffuse_color == (0.0, 1.0, 0.0)
    assert snap2.materials["/Looks/blue"] is snap1.materials["/Looks/blue"]
    assert mesh_of(snap2, "/a") is mesh_of(snap1, "/a")
    delegate.close()


def test_resync_adds_and_removes_prims(stage):
    quad(stage, "/a")
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    delegate.sync(0.0)
    quad(stage, "/b")
    snap, dirty = delegate.sync(0.0)
    assert dirty == {"/b": dirty["/b"]} and dirty["/b"] & Dirty.ADDED
    stage.RemovePrim("/a")
    snap, dirty = delegate.sync(0.0)
    assert dirty == {"/a": Dirty.REMOVED} and [m.prim_path for m in snap.meshes] == ["/b"]
    stage.GetPrimAtPath("/b").SetActive(False)
    snap, dirty = delegate.sync(0.0)
    assert dirty == {"/b": Dirty.REMOVED} and snap.meshes == ()
    delegate.close()


def test_binding_change_dirties_mesh_and_adds_material(stage):
    mesh = quad(stage, "/a")
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    snap, _ = delegate.sync(0.0)
    assert mesh_of(snap, "/a").material_path is None and snap.materials == {}
    bind(mesh.GetPrim(), preview_material(stage, "/Looks/m"))
    snap, dirty = delegate.sync(0.0)
    assert dirty["/a"] & Dirty.MATERIAL_BINDING and dirty["/Looks/m"] & Dirty.ADDED
    assert mesh_of(snap, "/a").material_path == "/Looks/m" and "/Looks/m" in snap.materials
    delegate.close()


def test_close_revokes_listener(stage):
    quad(stage, "/a")
    delegate = UsdSceneDelegate(stage, RenderSettings())
    delegate.sync(0.0)
    delegate.close()
    stage.GetPrimAtPath("/a").GetAttribute("points").Set([(0, 0, 0), (3, 0, 0), (3, 3, 0)])
    assert delegate._notices.resynced == [] and delegate._notices.changed == []


def test_time_sampled_points_and_color_are_reread(stage):
    mesh = quad(stage, "/q")
    mesh.GetPointsAttr().Set([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], 1.0)
    mesh.GetPointsAttr().Set([(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], 2.0)
    color = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant)
    color.Set([(1, 0, 0)], 1.0)
    color.Set([(0, 0, 1)], 2.0)
    quad(stage, "/still", z=1.0)
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    delegate.sync(1.0)
    snap, dirty = delegate.sync(2.0)
    assert set(dirty) == {"/q"} and dirty["/q"] & Dirty.POINTS and dirty["/q"] & Dirty.PRIMVARS
    q = mesh_of(snap, "/q")
    assert q.points.max() == 2.0 and np.allclose(q.colors, [0, 0, 1])
    delegate.close()
