"""``UsdGeom.Camera`` → :class:`CameraData`, and usdrecord's camera selection rules.

USD apertures, aperture offsets and focal length are in tenths of a scene unit
(``Gf.Camera.APERTURE_UNIT``); CameraData stores scene units, so every one is divided
by 10 here. The clipping range is in scene units already.
"""

from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from ..errors import CameraError
from ..snapshot import CameraData, Projection
from .framing import framing_camera

DEFAULT_CAMERA_NAME = "main_cam"
USD_LENS_UNIT = 10.0          # USD lens values are tenths of a scene unit
DEFAULT_ASPECT = 1.5          # 36 × 24 film back when the image height is not given
CAMERA_SETTINGS_KEY, BOUND_CAMERA_KEY = "cameraSettings", "boundCamera"   # usdview's
MAX_LISTED_CAMERAS = 10       # cameras named in an unknown-camera error


def read_camera(prim, time, world_from_camera: np.ndarray) -> CameraData:
    """Camera at ``time`` placed by ``world_from_camera`` (column-vector 4×4)."""
    cam = UsdGeom.Camera(prim)

    def get(attr):
        return attr.Get(time)

    ortho = get(cam.GetProjectionAttr()) == UsdGeom.Tokens.orthographic
    near, far = get(cam.GetClippingRangeAttr())
    return CameraData(
        str(prim.GetPath()), world_from_camera,
        Projection.ORTHOGRAPHIC if ortho else Projection.PERSPECTIVE,
        focal_length=get(cam.GetFocalLengthAttr()) / USD_LENS_UNIT,
        horizontal_aperture=get(cam.GetHorizontalApertureAttr()) / USD_LENS_UNIT,
        vertical_aperture=get(cam.GetVerticalApertureAttr()) / USD_LENS_UNIT,
        horizontal_aperture_offset=get(cam.GetHorizontalApertureOffsetAttr()) / USD_LENS_UNIT,
        vertical_aperture_offset=get(cam.GetVerticalApertureOffsetAttr()) / USD_LENS_UNIT,
        near=float(near), far=float(far))


def find_camera(stage, name_or_path: str | None, settings, time_code=None) -> CameraData:
    """usdrecord's rules: a prim path or a prim name (first match in traversal order);
    None → ``main_cam`` if a camera has that name, else the camera the root layer's
    ``customLayerData.cameraSettings.boundCamera`` names (what usdview saves), else a
    framing camera that sees the stage bounds of ``settings.purposes``. A requested
    camera that is missing or not a Camera raises :class:`CameraError` naming it and the
    cameras the stage has."""
    time = Usd.TimeCode.Default() if time_code is None else Usd.TimeCode(time_code)
    prim = _lookup(stage, name_or_path or DEFAULT_CAMERA_NAME)
    if name_or_path is None and prim is None:
        prim = _bound_camera(stage)
        if prim is None:
            return _framing(stage, settings, time)
    if prim is None or not prim.IsA(UsdGeom.Camera):
        what = ("not found" if prim is None else
                f"<{prim.GetPath()}> is a {prim.GetTypeName() or 'typeless prim'}, not a Camera")
        raise CameraError(f"camera {name_or_path or DEFAULT_CAMERA_NAME!r}: {what}; "
                          f"{_camera_list(stage)}")
    xform = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time)
    return read_camera(prim, time, np.array(xform).T)


def _bound_camera(stage):
    """The Camera prim ``customLayerData.cameraSettings.boundCamera`` names, or None."""
    settings = stage.GetRootLayer().customLayerData.get(CAMERA_SETTINGS_KEY) or {}
    path = settings.get(BOUND_CAMERA_KEY) if hasattr(settings, "get") else None
    prim = _lookup(stage, str(path)) if path and str(path).startswith("/") else None
    return prim if prim is not None and prim.IsA(UsdGeom.Camera) else None


def stage_cameras(stage) -> list[str]:
    return [str(p.GetPath()) for p in stage.Traverse(Usd.TraverseInstanceProxies())
            if p.IsA(UsdGeom.Camera)]


def _camera_list(stage) -> str:
    cameras = stage_cameras(stage)
    if not cameras:
        return "the stage has no cameras (omit --camera for a framing camera)"
    shown = ", ".join(cameras[:MAX_LISTED_CAMERAS])
    more = f" and {len(cameras) - MAX_LISTED_CAMERAS} more" if len(cameras) > MAX_LISTED_CAMERAS \
        else ""
    return f"cameras on the stage: {shown}{more}"


def _lookup(stage, name_or_path: str):
    if name_or_path.startswith("/"):
        if not Sdf.Path.IsValidPathString(name_or_path):
            return None
        prim = stage.GetPrimAtPath(name_or_path)
        return prim if prim and prim.IsActive() else None
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        if prim.GetName() == name_or_path and prim.IsA(UsdGeom.Camera):
            return prim
    return None


def _framing(stage, settings, time) -> CameraData:
    cache = UsdGeom.BBoxCache(time, list(settings.purposes), useExtentsHint=True)
    box = cache.ComputeWorldBound(stage.GetPseudoRoot()).ComputeAlignedRange()
    aspect = settings.width / settings.height if settings.height else DEFAULT_ASPECT
    if box.IsEmpty():
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    else:
        lo, hi = np.array(box.GetMin()), np.array(box.GetMax())
    return framing_camera(lo, hi, UsdGeom.GetStageUpAxis(stage), aspect)

