"""UsdLux lights (:class:`LightData`) → Mitsuba 3 emitters (pure data; Mitsuba not imported).

Each light entry (``kinds.py``) names its builder here; ``export.py`` checks and calls it.
The reference follows the UsdLux schema where our reader simplifies it, and refuses what
Mitsuba cannot express (:class:`ExportError`).
The mapping per light type: docs/model.md § delegate/lighting/mitsuba.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ExportError
from ..snapshot import LightData, LightType

IMAGE_PLACEHOLDER = "<image:{}>"
SUN_PLACEHOLDER = "<sun:{}>"     # to_light x,y,z, angular diameter (deg), irradiance r,g,b
FLIP_Z = np.diag([1.0, -1.0, -1.0, 1.0])   # 180° about x: the shape's +Z becomes −Z
UNIFORM_SCALE_TOLERANCE = 1e-6             # relative: a sphere light's scale must be uniform
NO_CONE = 180.0                            # LightData.cone_angle without a ShapingAPI cone
NON_EMITTING = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}


@dataclass(frozen=True)
class WorldShape:
    """A light's emitting surface in the world: ``to_world`` places Mitsuba's canonical
    shape (unit sphere, [−1, 1]² rectangle, unit disk; normal +Z) at the light's world
    size; ``area`` is the world-space emitting area, ``authored_area`` the area our
    reader's ``normalize`` divided by (the same: the reader's sizes are the world's)."""

    to_world: np.ndarray
    area: float
    authored_area: float


def world_shape(light: LightData) -> WorldShape:
    """The emitting surface of a sphere, rect or disk light as UsdLux defines it: the
    authored size transformed by the light's world matrix (scale included)."""
    m = np.asarray(light.world_from_light, np.float64)
    if light.light_type is LightType.SPHERE:
        _uniform_scale(light)
        r = light.radius
        to_world = np.diag([r, r, r, 1.0])
        to_world[:3, 3] = m[:3, 3]
        area = 4.0 * math.pi * r * r
        return WorldShape(to_world, area, area)
    if np.linalg.det(m[:3, :3]) <= 0.0:
        raise ExportError(f"<{light.prim_path}>: a mirrored or degenerate transform")
    rotation = np.eye(4)
    rotation[:3, :3] = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
    rotation[:3, 3] = m[:3, 3]
    if light.light_type is LightType.RECT:
        size = np.diag([light.width / 2.0, light.height / 2.0, 1.0, 1.0])
        area = light.width * light.height
    elif light.light_type is LightType.DISK:
        size = np.diag([light.radius, light.radius, 1.0, 1.0])
        area = math.pi * light.radius ** 2
    else:
        raise ExportError(f"<{light.prim_path}>: {light.light_type} has no canonical shape")
    return WorldShape(rotation @ size @ FLIP_Z, area, area)


def world_radiance(light: LightData, shape: WorldShape) -> np.ndarray:
    """L of the world-space emitter: under ``normalize`` UsdLux divides by the world area,
    our reader by the authored one, so the stored radiance is rescaled by their ratio."""
    L = np.asarray(light.radiance, np.float64)
    if light.normalize and shape.area > 0.0:
        return L * (shape.authored_area / shape.area)
    return L


def _uniform_scale(light: LightData) -> float:
    a = np.asarray(light.world_from_light, np.float64)[:3, :3]
    gram = a.T @ a
    s2 = float(np.trace(gram) / 3.0)
    if s2 <= 0.0 or np.abs(gram - s2 * np.eye(3)).max() > UNIFORM_SCALE_TOLERANCE * s2:
        raise ExportError(f"<{light.prim_path}>: a sphere light under a non-uniform scale "
                          "(an ellipsoid) is not exported")
    return math.sqrt(s2)


def distant_emitter(light, sun_angle, images):
    if sun_angle > 0.0:
        params = ",".join(f"{x:.9g}" for x in (*light.to_light, sun_angle, *light.irradiance))
        return {"type": "envmap", "filename": SUN_PLACEHOLDER.format(params)}
    return {"type": "directional", "direction": _vec(-light.to_light),
            "irradiance": _rgb(light.irradiance)}


def sphere_emitter(light, sun_angle, images):
    if light.radius == 0.0:
        return _spot(light) if light.cone_angle < NO_CONE else \
            {"type": "point", "position": _vec(light.position), "intensity": _rgb(light.intensity)}
    return _area_shape("sphere", light)


def _spot(light) -> dict:
    cone = float(light.cone_angle)
    if light.cone_softness > 0.0:
        raise ExportError(f"<{light.prim_path}>.inputs:shaping:cone:softness = "
                          f"{light.cone_softness}: UsdLux's smoothstep edge has no Mitsuba "
                          "counterpart (spot ramps linearly); only softness 0 is exported")
    m = np.asarray(light.world_from_light, np.float64)
    axis = -m[:3, 2] / np.linalg.norm(m[:3, 2])
    return {"type": "spot", "intensity": _rgb(light.intensity), "cutoff_angle": cone,
            "beam_width": cone,
            "to_world": {"look_at": {"origin": _vec(light.position),
                                     "target": _vec(light.position + axis),
                                     "up": _vec(m[:3, 1] / np.linalg.norm(m[:3, 1]))}}}


def _area_shape(kind: str, light) -> dict:
    if light.cone_angle < NO_CONE:
        raise ExportError(f"<{light.prim_path}>.inputs:shaping:cone:angle: shaping on an area "
                          "light is not exported")
    shape = world_shape(light)
    return {"type": kind, "to_world": matrix(shape.to_world), "bsdf": dict(NON_EMITTING),
            "emitter": {"type": "area", "radiance": _rgb(world_radiance(light, shape))}}


def rect_emitter(light, sun_angle, images):
    return _area_shape("rectangle", light)


def disk_emitter(light, sun_angle, images):
    return _area_shape("disk", light)


def cylinder_emitter(light, sun_angle, images):
    """UsdLux's CylinderLight (along its X axis, no caps) → Mitsuba's open ``cylinder``
    from p0 to p1 with an ``area`` emitter of the world radiance."""
    if light.cone_angle < NO_CONE:
        raise ExportError(f"<{light.prim_path}>.inputs:shaping:cone:angle: shaping on an area "
                          "light is not exported")
    x = np.asarray(light.world_from_light, np.float64)[:3, 0]
    half = x / np.linalg.norm(x) * (light.width / 2.0)
    return {"type": "cylinder", "p0": _vec(light.position - half),
            "p1": _vec(light.position + half), "radius": float(light.radius),
            "bsdf": dict(NON_EMITTING),
            "emitter": {"type": "area", "radiance": _rgb(light.radiance)}}


def dome_emitter(light, sun_angle, images):
    if not light.texture_file:
        return {"type": "constant", "radiance": _rgb(light.radiance)}
    if images is None:
        raise ExportError(f"<{light.prim_path}>: a textured dome needs an image table")
    from ..io.texture_image import TextureReadError, read_texture_image
    try:
        rgba = read_texture_image(light.texture_file, "auto")
    except (ImportError, OSError, TextureReadError) as e:
        raise ExportError(f"<{light.prim_path}>.inputs:texture:file: {e}") from e
    name = f"dome_{len(images)}"
    latlong = rgba[::-1, :, :3] * np.asarray(light.texture_scale, np.float32)  # rows top first
    images[name] = mitsuba_envmap(latlong)
    return {"type": "envmap", "filename": IMAGE_PLACEHOLDER.format(name),
            "to_world": matrix(dome_rotation(light.world_from_light))}


def mitsuba_envmap(latlong: np.ndarray) -> np.ndarray:
    """A lat-long image in our reader's convention (``shading/dome.py``: OpenEXR angles,
    texel (i, j) centred at u = (i + ½)/w, v = (j + ½)/h, rows top first, bilinear,
    clamped at the poles) → the (2h + 1, w) image Mitsuba's ``envmap`` reads identically.

    Mitsuba's angles are OpenEXR's in the emitter's frame (u = atan2(x, −z)/2π ≡
    (π − atan2(x, z))/2π, v = acos(y)/π) and its columns are centred as ours, but its row j
    lies at v = j/(H − 1), poles included. With H − 1 = 2h its odd rows are our rows, its
    even rows their midpoints and its first and last our edge rows (the clamp), so its
    bilinear lookup equals ours at every direction, with no resampling blur."""
    src = np.asarray(latlong, np.float32)
    h = src.shape[0]
    out = np.empty((2 * h + 1,) + src.shape[1:], np.float32)
    out[1::2] = src
    out[2:-1:2] = 0.5 * (src[:-1] + src[1:])
    out[0], out[-1] = src[0], src[-1]
    return out


def dome_rotation(world_from_dome) -> np.ndarray:
    """The dome's rotation (4×4, no translation, scale divided out of each axis)."""
    r = np.asarray(world_from_dome, np.float64)[:3, :3]
    out = np.eye(4)
    out[:3, :3] = r / np.linalg.norm(r, axis=0, keepdims=True)
    return out


def matrix(m) -> dict:
    """A 4×4 column-vector transform in the description (``render.py`` resolves it)."""
    return {"matrix": [[float(x) for x in row] for row in np.asarray(m, np.float64)]}


def _vec(v) -> list[float]:
    return [float(x) for x in v]


def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(x) for x in v]}
