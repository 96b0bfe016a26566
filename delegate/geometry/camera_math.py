"""Camera and light projection matrices, GL-free (column-vector convention).

Follows ``GfCamera::GetFrustum``: the perspective window at unit distance is
``(±aperture/2 + offset) / focal_length``; orthographic windows are the apertures in
scene units. When the image aspect differs from the aperture's, the window is
*expanded* in the short dimension (CameraUtil's ``Fit`` policy, Hydra's default) so
nothing the camera frames is cropped.
"""

from __future__ import annotations

import numpy as np

from ..snapshot import CameraData, Projection


def conformed_window(camera: CameraData, image_aspect: float) -> tuple[float, float, float, float]:
    """(left, right, bottom, top) of the window: unit-distance for perspective,
    scene units for orthographic."""
    half_w, half_h = camera.horizontal_aperture / 2.0, camera.vertical_aperture / 2.0
    cam_aspect = half_w / half_h
    if image_aspect > cam_aspect:
        half_w = half_h * image_aspect
    else:
        half_h = half_w / image_aspect
    cx, cy = camera.horizontal_aperture_offset, camera.vertical_aperture_offset
    left, right, bottom, top = cx - half_w, cx + half_w, cy - half_h, cy + half_h
    if camera.projection == Projection.PERSPECTIVE:
        f = camera.focal_length
        return left / f, right / f, bottom / f, top / f
    return left, right, bottom, top


def frustum_matrix(left, right, bottom, top, near, far) -> np.ndarray:
    """glFrustum with (left, right, bottom, top) given at unit distance."""
    left, right, bottom, top = left * near, right * near, bottom * near, top * near
    return np.array([
        [2 * near / (right - left), 0, (right + left) / (right - left), 0],
        [0, 2 * near / (top - bottom), (top + bottom) / (top - bottom), 0],
        [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0, 0, -1, 0]], dtype=np.float64)


def ortho_matrix(left, right, bottom, top, near, far) -> np.ndarray:
    return np.array([
        [2 / (right - left), 0, 0, -(right + left) / (right - left)],
        [0, 2 / (top - bottom), 0, -(top + bottom) / (top - bottom)],
        [0, 0, -2 / (far - near), -(far + near) / (far - near)],
        [0, 0, 0, 1]], dtype=np.float64)


def clip_from_camera(camera: CameraData, image_aspect: float) -> np.ndarray:
    left, right, bottom, top = conformed_window(camera, image_aspect)
    if camera.projection == Projection.PERSPECTIVE:
        return frustum_matrix(left, right, bottom, top, camera.near, camera.far)
    return ortho_matrix(left, right, bottom, top, camera.near, camera.far)


def camera_from_world(camera: CameraData) -> np.ndarray:
    return np.linalg.inv(camera.world_from_camera)


def look_at(eye, target, up) -> np.ndarray:
    """world_from_camera for a camera at ``eye`` looking at ``target`` (gluLookAt inverse)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    if abs(np.dot(fwd, up / np.linalg.norm(up))) > 0.999:
        up = np.array([0.0, 0.0, 1.0]) if abs(fwd[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, -fwd, eye
    return m


def project_points(world_points, camera: CameraData, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (x right, y down from the top-left corner, pixel centres at +0.5)
    of world points, as the rasterizer places them."""
    p = np.c_[np.asarray(world_points, dtype=np.float64), np.ones(len(world_points))]
    clip = p @ (clip_from_camera(camera, width / height) @ camera_from_world(camera)).T
    ndc = clip[:, :3] / clip[:, 3:4]
    x = (ndc[:, 0] + 1) * 0.5 * width
    y = (1 - ndc[:, 1]) * 0.5 * height
    return np.c_[x, y]


def image_size(camera: CameraData, width: int, height: int | None) -> tuple[int, int]:
    """usdrecord: the height follows the camera's aperture aspect unless given."""
    if height is None:
        height = max(1, round(width / camera.aspect))
    return int(width), int(height)
