"""Our projection matrices against Gf's frustum, and the framing of points to pixels."""

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from delegate.geometry.camera_math import clip_from_camera, look_at, project_points
from delegate.snapshot import CameraData, Projection


def _gf_camera(proj, fl, ha, va, ho, vo, near, far):
    cam = Gf.Camera()
    cam.projection = Gf.Camera.Perspective if proj == Projection.PERSPECTIVE else Gf.Camera.Orthographic
    cam.focalLength, cam.horizontalAperture, cam.verticalAperture = fl, ha, va
    cam.horizontalApertureOffset, cam.verticalApertureOffset = ho, vo
    cam.clippingRange = Gf.Range1f(near, far)
    return cam


@pytest.mark.parametrize("proj", [Projection.PERSPECTIVE, Projection.ORTHOGRAPHIC])
@pytest.mark.parametrize("offsets", [(0.0, 0.0), (3.0, -2.0)])
def test_projection_matches_gf_frustum(proj, offsets):
    # USD values in tenths of a scene unit; CameraData holds scene units (÷10)
    fl, ha, va, near, far = 50.0, 36.0, 24.0, 0.5, 200.0
    ho, vo = offsets
    gf = _gf_camera(proj, fl, ha, va, ho, vo, near, far)
    ours = CameraData("/c", np.eye(4), proj, fl / 10, ha / 10, va / 10, ho / 10, vo / 10, near, far)
    expected = np.array(gf.frustum.ComputeProjectionMatrix()).T
    np.testing.assert_allclose(clip_from_camera(ours, ha / va), expected, rtol=1e-6, atol=1e-9)


def test_points_project_to_predicted_pixels_through_usd_camera():
    stage = Usd.Stage.CreateInMemory()
    cam = UsdGeom.Camera.Define(stage, "/cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0.5, -0.25, 10))
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateHorizontalApertureAttr(20.0)
    cam.CreateVerticalApertureAttr(10.0)
    gf = cam.GetCamera(Usd.TimeCode.Default())
    ours = CameraData("/cam", np.array(gf.transform).T, Projection.PERSPECTIVE, 3.5, 2.0, 1.0,
                      near=1.0, far=100.0)
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, -2.0], [-1.0, 0.2, 3.0]])
    px = project_points(pts, ours, 200, 100)
    vp = gf.frustum.ComputeViewMatrix() * gf.frustum.ComputeProjectionMatrix()
    for p, (x, y) in zip(pts, px):
        ndc = vp.Transform(Gf.Vec3d(*p))
        assert x == pytest.approx((ndc[0] + 1) * 100, abs=1e-6)
        assert y == pytest.approx((1 - ndc[1]) * 50, abs=1e-6)


def test_look_at_is_orthonormal_and_aims():
    m = look_at([1, 2, 3], [0, 0, 0], [0, 1, 0])
    r = m[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    fwd = -r[:, 2]
    np.testing.assert_allclose(fwd, -np.array([1, 2, 3]) / np.sqrt(14), atol=1e-12)
