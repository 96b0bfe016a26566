"""Cameras: USD tenths-of-a-unit lens values, selection rules, framing camera."""

import numpy as np
import pytest
from pxr import Gf, UsdGeom

from delegate.errors import CameraError
from delegate.settings import RenderSettings
from delegate.snapshot import Projection
from delegate.usd.camera import find_camera
from delegate.usd.framing import FRAMING_CAMERA_PATH, framing_camera

from .usd_helpers import quad, snapshot


def define_camera(stage, path, ortho=False):
    cam = UsdGeom.Camera.Define(stage, path)
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic if ortho else UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(24.0)
    cam.CreateHorizontalApertureOffsetAttr(1.5)
    cam.CreateVerticalApertureOffsetAttr(-2.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.5, 250.0))
    cam.AddTranslateOp().Set((1, 2, 10))
    return cam


def test_camera_values_in_scene_units(stage):
    define_camera(stage, "/cams/shot")
    define_camera(stage, "/cams/top", ortho=True)
    snap = snapshot(stage, strict=True)
    cam = snap.cameras["/cams/shot"]
    assert cam.projection is Projection.PERSPECTIVE
    assert (cam.focal_length, cam.horizontal_aperture, cam.vertical_aperture) == \
        pytest.approx((3.5, 3.6, 2.4))
    assert (cam.horizontal_aperture_offset, cam.vertical_aperture_offset) == \
        pytest.approx((0.15, -0.2))
    assert (cam.near, cam.far) == pytest.approx((0.5, 250.0))
    assert np.allclose(cam.world_from_camera[:3, 3], [1, 2, 10])
    assert snap.cameras["/cams/top"].projection is Projection.ORTHOGRAPHIC


def test_find_camera_rules(stage):
    define_camera(stage, "/cams/shot")
    settings = RenderSettings()
    assert find_camera(stage, "shot", settings).prim_path == "/cams/shot"
    assert find_camera(stage, "/cams/shot", settings).prim_path == "/cams/shot"
    quad(stage, "/geo")
    assert find_camera(stage, None, settings).prim_path == FRAMING_CAMERA_PATH
    define_camera(stage, "/x/main_cam")
    assert find_camera(stage, None, settings).prim_path == "/x/main_cam"
    with pytest.raises(CameraError, match="nope"):
        find_camera(stage, "nope", settings)
    with pytest.raises(CameraError, match="/geo"):
        find_camera(stage, "/geo", settings)


def project(cam, p):
    """Point → normalised image coordinates in [-1, 1] (perspective, no offsets)."""
    c = np.linalg.inv(cam.world_from_camera) @ np.append(p, 1.0)
    x = cam.focal_length * c[0] / -c[2] / (cam.horizontal_aperture / 2)
    y = cam.focal_length * c[1] / -c[2] / (cam.vertical_aperture / 2)
    return np.array([x, y]), -c[2]


@pytest.mark.parametrize("up_axis", ["Y", "Z"])
@pytest.mark.parametrize("aspect", [1.5, 0.5])
def test_framing_camera_sees_the_bounds(up_axis, aspect):
    lo, hi = np.array([-3.0, 1.0, 2.0]), np.array([5.0, 2.0, 9.0])
    cam = framing_camera(lo, hi, up_axis, aspect)
    assert cam.focal_length == pytest.approx(5.0) and cam.horizontal_aperture == pytest.approx(3.6)
    assert cam.aspect == pytest.approx(aspect)
    up = 1 if up_axis == "Y" else 2
    assert np.allclose(cam.world_from_camera[:3, 1], np.eye(3)[up])      # image up = stage up
    for corner in np.array(np.meshgrid(*zip(lo, hi))).T.reshape(-1, 3):
        xy, depth = project(cam, corner)
        assert np.abs(xy).max() < 1.0 and cam.near < depth < cam.far


def test_framing_camera_from_stage_bounds_z_up(stage):
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.Sphere.Define(stage, "/ball").AddTranslateOp().Set((0, 0, 3))
    cam = find_camera(stage, None, RenderSettings())
    xy, _ = project(cam, np.array([0.0, 0.0, 4.0]))
    assert abs(xy[0]) < 1e-9 and 0 < xy[1] < 1


def test_bound_camera_from_custom_layer_data(stage):
    """usdview saves the viewed camera in customLayerData.cameraSettings.boundCamera:
    used when no camera is named main_cam (main_cam still wins)."""
    quad(stage, "/geo")
    define_camera(stage, "/cams/layout")
    stage.GetRootLayer().customLayerData = {"cameraSettings": {"boundCamera": "/cams/layout"}}
    settings = RenderSettings()
    assert find_camera(stage, None, settings).prim_path == "/cams/layout"
    stage.GetRootLayer().customLayerData = {"cameraSettings": {"boundCamera": "/geo"}}
    assert find_camera(stage, None, settings).prim_path == FRAMING_CAMERA_PATH   # not a camera
    stage.GetRootLayer().customLayerData = {"cameraSettings": {"boundCamera": "/cams/layout"}}
    define_camera(stage, "/x/main_cam")
    assert find_camera(stage, None, settings).prim_path == "/x/main_cam"


def test_unknown_camera_lists_the_cameras(stage):
    define_camera(stage, "/cams/a")
    define_camera(stage, "/cams/b")
    with pytest.raises(CameraError) as e:
        find_camera(stage, "c", RenderSettings())
    assert str(e.value) == "camera 'c': not found; cameras on the stage: /cams/a, /cams/b"
    empty = type(stage).CreateInMemory()
    with pytest.raises(CameraError, match="the stage has no cameras"):
        find_camera(empty, "c", RenderSettings())
