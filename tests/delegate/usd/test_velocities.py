"""Points at a time code: velocities extrapolation (UsdGeom's rule) and USD's linear
interpolation; time-varying transforms, primvars and visibility read through the delegate."""

import numpy as np
from pxr import UsdGeom

from delegate.dirty import Dirty
from delegate.settings import RenderSettings
from delegate.usd.scene_delegate import UsdSceneDelegate
from delegate.usd.velocities import points_at_time

from .usd_helpers import mesh_of, quad, snapshot

TCPS = 24.0
SQUARE = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], np.float64)


def sampled_quad(stage, velocities=True, velocity_times=(1.0, 3.0)):
    """Quad points sampled at 1 and 3 (moving +10 in x); velocities 24 units/s along +y."""
    stage.SetTimeCodesPerSecond(TCPS)
    mesh = quad(stage, "/q")
    mesh.GetPointsAttr().Set(SQUARE.tolist(), 1.0)
    mesh.GetPointsAttr().Set((SQUARE + [10, 0, 0]).tolist(), 3.0)
    if velocities:
        for t in velocity_times:
            mesh.CreateVelocitiesAttr().Set([(0, 24, 0)] * 4, t)
    return mesh


def test_velocities_extrapolate_from_the_sample_below(stage):
    mesh = sampled_quad(stage)
    for t, base, sample in ((1.5, SQUARE, 1.0), (2.0, SQUARE, 1.0), (3.0, SQUARE + [10, 0, 0], 3.0),
                            (4.0, SQUARE + [10, 0, 0], 3.0), (0.5, SQUARE, 1.0)):
        expected = base + np.array([0, 24, 0]) * (t - sample) / TCPS     # p + v·Δt/tcps
        got = points_at_time(mesh, t)
        assert np.allclose(got, expected, atol=1e-6), t
        assert np.allclose(got, np.array(UsdGeom.PointBased(mesh).ComputePointsAtTime(t, t)),
                           atol=1e-6)


def test_without_velocities_points_interpolate_linearly(stage):
    mesh = sampled_quad(stage, velocities=False)
    for t in (0.0, 1.0, 1.5, 2.25, 3.0, 9.0):
        expected = np.asarray(mesh.GetPointsAttr().Get(t), np.float64)
        assert np.allclose(points_at_time(mesh, t), expected)
    assert np.allclose(points_at_time(mesh, 2.0), SQUARE + [5, 0, 0])


def test_misaligned_or_mismatched_velocities_fall_back_to_interpolation(stage):
    mesh = sampled_quad(stage, velocity_times=(2.0,))           # not on the points' samples
    assert np.allclose(points_at_time(mesh, 1.5), SQUARE + [2.5, 0, 0])
    mesh.GetVelocitiesAttr().Set([(0, 24, 0)] * 3, 1.0)         # 3 velocities for 4 points
    assert np.allclose(points_at_time(mesh, 1.5), SQUARE + [2.5, 0, 0])


def test_accelerations_add_half_a_dt_squared(stage):
    mesh = sampled_quad(stage)
    mesh.CreateAccelerationsAttr().Set([(48, 0, 0)] * 4, 1.0)
    dt = 0.5 / TCPS
    expected = SQUARE + np.array([0, 24, 0]) * dt + 0.5 * np.array([48, 0, 0]) * dt * dt
    assert np.allclose(points_at_time(mesh, 1.5), expected)


def test_delegate_reads_velocity_points_and_marks_points_dirty(stage):
    sampled_quad(stage)
    quad(stage, "/still", z=2.0)
    delegate = UsdSceneDelegate(stage, RenderSettings(strict=True))
    delegate.sync(1.0)
    snap, dirty = delegate.sync(1.5)
    assert dirty == {"/q": Dirty.POINTS | Dirty.NORMALS}
    assert np.allclose(np.unique(mesh_of(snap, "/q").points[:, 1]), [0.5, 1.5])
    delegate.close()


def test_transforms_primvars_visibility_interpolate_as_usd_does(stage):
    xf = UsdGeom.Xform.Define(stage, "/mover")
    op = xf.AddTranslateOp()
    op.Set((0, 0, 0), 1.0)
    op.Set((8, 0, 0), 3.0)
    cam = UsdGeom.Camera.Define(stage, "/mover/cam")
    cam.CreateFocalLengthAttr().Set(20.0, 1.0)
    cam.GetFocalLengthAttr().Set(40.0, 3.0)
    mesh = quad(stage, "/mover/q")
    color = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant)
    color.Set([(1, 0, 0)], 1.0)
    color.Set([(0, 0, 1)], 3.0)
    mesh.CreateVisibilityAttr().Set(UsdGeom.Tokens.inherited, 1.0)
    mesh.GetVisibilityAttr().Set(UsdGeom.Tokens.invisible, 2.0)
    snap = snapshot(stage, time=1.5, strict=True)
    q = mesh_of(snap, "/mover/q")
    assert np.allclose(q.world_from_object[:3, 3], [2, 0, 0])                 # linear
    assert np.allclose(q.colors[0], [0.75, 0, 0.25]) and q.visible           # token: held
    assert np.isclose(snap.cameras["/mover/cam"].focal_length, 2.5)          # 25 mm / 10
    assert np.allclose(snap.cameras["/mover/cam"].world_from_camera[:3, 3], [2, 0, 0])
    assert not mesh_of(snapshot(stage, time=2.5, strict=True), "/mover/q").visible
