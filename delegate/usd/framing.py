"""The default camera when a stage has none: usdrecord's "frame the whole stage"."""

from __future__ import annotations

import numpy as np

from ..snapshot import CameraData, Projection

FRAMING_CAMERA_PATH = "/__hdjade_framing_camera"   # not a prim: marks the synthetic camera
FOCAL_LENGTH_MM = 50.0          # USD value, tenths of a scene unit
HORIZONTAL_APERTURE_MM = 36.0   # USD value, tenths of a scene unit (35 mm film back)
MARGIN = 1.05                   # the bounding sphere fills 1/MARGIN of the narrow half-fov


def framing_camera(bounds_lo, bounds_hi, up_axis: str, aspect: float) -> CameraData:
    """A 50 mm perspective camera whose frustum contains the bounding sphere of the box.

    Y-up stages are seen from +Z looking down -Z; Z-up stages from -Y looking down +Y,
    with the stage's up axis as the image's up. ``aspect`` = width / height. Apertures
    and focal length are returned in scene units (USD value / 10); empty or non-finite
    bounds frame the unit cube about the origin."""
    lo, hi = np.asarray(bounds_lo, float), np.asarray(bounds_hi, float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)):
        lo, hi = -np.ones(3) / 2, np.ones(3) / 2
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    focal = FOCAL_LENGTH_MM / 10.0
    h_ap = HORIZONTAL_APERTURE_MM / 10.0
    v_ap = h_ap / aspect
    half_fov = np.arctan(min(h_ap, v_ap) / 2 / focal)
    distance = MARGIN * radius / np.sin(half_fov)
    back = np.array([0.0, 0.0, 1.0]) if up_axis.upper() == "Y" else np.array([0.0, -1.0, 0.0])
    up = np.array([0.0, 1.0, 0.0]) if up_axis.upper() == "Y" else np.array([0.0, 0.0, 1.0])
    world_from_camera = np.eye(4)
    world_from_camera[:3, 0] = np.cross(up, back)
    world_from_camera[:3, 1] = up
    world_from_camera[:3, 2] = back
    world_from_camera[:3, 3] = centre + distance * back
    return CameraData(FRAMING_CAMERA_PATH, world_from_camera, Projection.PERSPECTIVE,
                      focal, h_ap, v_ap, near=max(distance - radius, 1e-3 * radius) * 0.5,
                      far=(distance + radius) * 2.0)
