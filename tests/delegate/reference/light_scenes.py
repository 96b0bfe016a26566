"""Small analytic light scenes for the exporter tests: a grey Lambert plane (y = 0, facing
+Y) or sphere seen by a camera, lit by one UsdLux light, read through the delegate's USD
path; and the closed-form irradiance each light delivers."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Usd, UsdGeom

from delegate.bench import look_stage as L
from delegate.geometry.camera_math import look_at
from delegate.settings import RenderSettings
from delegate.usd.camera import find_camera
from delegate.usd.scene_delegate import UsdSceneDelegate

ALBEDO = 0.5
PLANE_HALF = 4.0                   # the plane spans ±this in x and z
CAMERA_HEIGHT = 3.0                # the plane camera looks straight down from here
PLANE_TAN_HALF = 0.15              # its half field: it sees ±0.45 of the plane
SPHERE_RADIUS = 1.0
SPHERE_EYE = 4.0                   # the sphere camera sits on +Z at this distance
SPHERE_TAN_HALF = 0.3


def new_stage():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    return stage


def _camera(stage, eye, target, up, tan_half):
    cam = UsdGeom.Camera.Define(stage, "/World/cam")
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(2 * tan_half * 50.0)
    cam.CreateVerticalApertureAttr(2 * tan_half * 50.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.01, 100.0))
    UsdGeom.Xformable(cam.GetPrim()).AddTransformOp().Set(
        Gf.Matrix4d(look_at(eye, target, up).T.tolist()))


def plane_stage():
    """The Lambert plane and a camera looking straight down at its centre."""
    stage = new_stage()
    L.floor(stage, "/World/plane", 0.0, L.lambert_material(stage, "/World/Looks/Grey", ALBEDO),
            size=2 * PLANE_HALF)
    _camera(stage, [0, CAMERA_HEIGHT, 0], [0, 0, 0], [0, 0, -1], PLANE_TAN_HALF)
    return stage


def sphere_stage():
    """The Lambert sphere (r 1 at the origin) and a camera on +Z looking at it."""
    stage = new_stage()
    sphere = UsdGeom.Sphere.Define(stage, "/World/ball")
    sphere.CreateRadiusAttr(SPHERE_RADIUS)
    from pxr import UsdShade
    UsdShade.MaterialBindingAPI.Apply(sphere.GetPrim()).Bind(
        L.lambert_material(stage, "/World/Looks/Grey", ALBEDO))
    _camera(stage, [0, 0, SPHERE_EYE], [0, 0, 0], [0, 1, 0], SPHERE_TAN_HALF)
    return stage


def read(stage, width: int):
    """(snapshot, camera or None when the stage has none) through the delegate."""
    settings = RenderSettings(width=width, height=width)
    delegate = UsdSceneDelegate(stage, settings)
    try:
        snap, _ = delegate.sync(Usd.TimeCode.Default())
    finally:
        delegate.close()
    has_camera = stage.GetPrimAtPath("/World/cam").IsValid()
    return snap, find_camera(stage, "/World/cam", settings) if has_camera else None


def pixel_rays(camera, width: int, sub: int = 4):
    """(origin, directions (width, width, sub², 3)): sub×sub rays per pixel, row 0 at the
    top, through a square window of the camera's aperture."""
    tan_half = camera.horizontal_aperture / 2 / camera.focal_length
    f = (np.arange(width * sub) + 0.5) / (width * sub) * 2 - 1
    x, y = np.meshgrid(f * tan_half, -f * tan_half)
    local = np.stack([x, y, -np.ones_like(x)], -1)
    m = camera.world_from_camera
    d = local @ m[:3, :3].T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    d = d.reshape(width, sub, width, sub, 3).transpose(0, 2, 1, 3, 4).reshape(width, width, -1, 3)
    return m[:3, 3], d


def plane_points(camera, width: int, sub: int = 4):
    """The plane points (width, width, sub², 3) the rays of each pixel meet."""
    o, d = pixel_rays(camera, width, sub)
    t = -o[1] / d[..., 1]
    return o + t[..., None] * d


def sphere_normals(camera, width: int, sub: int = 4):
    """(normals, hit mask) of each pixel ray on the unit sphere at the origin."""
    o, d = pixel_rays(camera, width, sub)
    b = d @ o
    disc = b * b - (o @ o - SPHERE_RADIUS ** 2)
    hit = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0))
    p = o + t[..., None] * d
    return p / SPHERE_RADIUS, hit


def polygon_irradiance(points, normal, corners, radiance: float) -> np.ndarray:
    """Lambert's formula: E at ``points`` (…, 3) with ``normal`` from a polygon of uniform
    ``radiance`` (corners ordered so that their right-hand normal faces the points),
    E = L/2 · Σ_edges θ_k (n · ĝ_k), ĝ_k = unit(v_k × v_k+1), v = corner − point."""
    v = np.asarray(corners, float)[None] - np.asarray(points, float).reshape(-1, 1, 3)
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    w = np.roll(v, -1, axis=1)
    theta = np.arccos(np.clip((v * w).sum(-1), -1, 1))
    g = np.cross(v, w)
    g /= np.linalg.norm(g, axis=-1, keepdims=True)
    e = 0.5 * radiance * (theta * (g @ np.asarray(normal, float))).sum(-1)
    return np.abs(e).reshape(np.shape(points)[:-1])
