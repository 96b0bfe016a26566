"""UsdLux lights → :class:`LightData`. Units follow the UsdLux schema:

* ``L = intensity · 2^exposure · color`` (· blackbody RGB when enableColorTemperature),
  a radiance in the stage's light units; ``normalize`` divides it by the emitter's area.
* DistantLight, ``angle`` θ = angular *diameter* (degrees):
  ``E = L · π · sin²(θ/2)``; with ``normalize``, ``E = intensity · 2^exposure · color``
  and the stored radiance is ``E / (π sin²(θ/2))``. θ = 0 is a delta light: E = L.
* SphereLight: radius r = 0 or ``treatAsPoint`` → a point of radiant intensity ``J = L``.
  r > 0: ``J = L · π r²`` (the disc it presents), L ÷ 4πr² under ``normalize``.
* RectLight: ``J = L · width · height`` along its -Z, cosine lobe (L ÷ w·h when
  normalized). DiskLight: ``J = L · π r²`` (L ÷ π r² when normalized).
* DomeLight: ``radiance = L`` times an ``inputs:texture:file`` lat-long image (OpenEXR's
  mapping, pole along the dome's +Y: ``shading/dome.py``) when OpenImageIO can read it,
  else the colour alone with one warning; ``sh_radiance`` is its SH projection in world
  space (the dome's rotation applied), ``radiance`` its mean over the sphere.
* ShapingAPI ``inputs:shaping:cone:angle`` (half-angle, degrees) and ``cone:softness``;
  ShadowAPI ``inputs:shadow:enable``; ``inputs:diffuse`` / ``inputs:specular`` multipliers.
Light sizes are taken as authored (the transform's scale is not applied to them).
"""

from __future__ import annotations

import functools
import math
import os

import numpy as np
from pxr import UsdLux

from ..io.texture_image import TextureReadError, read_texture_image
from ..shading.dome import mean_radiance, project_latlong, uniform_sh
from ..snapshot import LightData, LightType
from .diagnostics import Diagnostics

LIGHT_TYPES = {"DistantLight": LightType.DISTANT, "SphereLight": LightType.SPHERE,
               "RectLight": LightType.RECT, "DiskLight": LightType.DISK,
               "DomeLight": LightType.DOME}
DOME_AVERAGE_SIZE = 512      # texels per side the dome average is computed at
NO_CONE = 180.0              # LightData.cone_angle when no ShapingAPI cone is authored


def _input(prim, name, time, default=None):
    attr = prim.GetAttribute(f"inputs:{name}")
    value = attr.Get(time) if attr else None
    return default if value is None else value


def base_radiance(prim, time) -> np.ndarray:
    """intensity · 2^exposure · color (· blackbody RGB), before normalisation."""
    api = UsdLux.LightAPI(prim)
    color = np.asarray(api.GetColorAttr().Get(time), np.float64)
    if api.GetEnableColorTemperatureAttr().Get(time):
        temp = api.GetColorTemperatureAttr().Get(time)
        color = color * np.asarray(UsdLux.BlackbodyTemperatureAsRgb(temp), np.float64)
    scale = api.GetIntensityAttr().Get(time) * 2.0 ** api.GetExposureAttr().Get(time)
    return color * scale


def read_light(prim, time, world_from_light: np.ndarray, diag: Diagnostics) -> LightData:
    """Light at ``time`` placed by ``world_from_light`` (column-vector 4×4)."""
    kind = LIGHT_TYPES[prim.GetTypeName()]
    api = UsdLux.LightAPI(prim)
    radiance = base_radiance(prim, time)
    normalize = bool(api.GetNormalizeAttr().Get(time))
    fields = _shape_terms(kind, prim, time, radiance, normalize, diag, world_from_light)
    cone_angle, softness = _cone(prim, time)
    return LightData(
        str(prim.GetPath()), kind, world_from_light,
        color=tuple(float(c) for c in api.GetColorAttr().Get(time)),
        cone_angle=cone_angle, cone_softness=softness,
        shadow=bool(_input(prim, "shadow:enable", time, True)),
        diffuse=float(api.GetDiffuseAttr().Get(time)),
        specular=float(api.GetSpecularAttr().Get(time)), normalize=normalize,
        **{k: (tuple(float(x) for x in v) if isinstance(v, np.ndarray) else v)
           for k, v in fields.items()})


def _shape_terms(kind, prim, time, L, normalize, diag, world_from_light) -> dict:
    if kind is LightType.DISTANT:
        return _distant(float(_input(prim, "angle", time, 0.53)), L, normalize)
    if kind is LightType.SPHERE:
        r = float(_input(prim, "radius", time, 0.5))
        treat_as_point = prim.GetAttribute("treatAsPoint")
        if r <= 0.0 or (treat_as_point and bool(treat_as_point.Get(time))):
            return {"radiance": L, "intensity": L, "radius": 0.0}
        return _area(L, normalize, 4.0 * math.pi * r * r, math.pi * r * r, radius=r)
    if kind is LightType.RECT:
        w = float(_input(prim, "width", time, 1.0))
        h = float(_input(prim, "height", time, 1.0))
        return _area(L, normalize, w * h, w * h, width=w, height=h)
    if kind is LightType.DISK:
        r = float(_input(prim, "radius", time, 0.5))
        return _area(L, normalize, math.pi * r * r, math.pi * r * r, radius=r)
    return _dome(prim, time, L, diag, world_from_light)


def _distant(angle_deg: float, L, normalize: bool) -> dict:
    solid = math.pi * math.sin(math.radians(angle_deg) / 2.0) ** 2   # π sin²(θ/2)
    if solid <= 0.0:
        return {"radiance": L, "irradiance": L, "angle": angle_deg}
    if normalize:
        return {"radiance": L / solid, "irradiance": L, "angle": angle_deg}
    return {"radiance": L, "irradiance": L * solid, "angle": angle_deg}


def _area(L, normalize: bool, emitting_area: float, projected_area: float, **size) -> dict:
    """``J = L · projected_area`` with L ÷ emitting_area under normalize."""
    if normalize and emitting_area > 0.0:
        L = L / emitting_area
    return {"radiance": L, "intensity": L * projected_area, **size}


def _cone(prim, time) -> tuple[float, float]:
    shaping = UsdLux.ShapingAPI(prim)
    angle_attr = shaping.GetShapingConeAngleAttr()
    if not (prim.HasAPI(UsdLux.ShapingAPI) or angle_attr.HasAuthoredValue()):
        return NO_CONE, 0.0
    angle = float(angle_attr.Get(time))
    softness = float(shaping.GetShapingConeSoftnessAttr().Get(time) or 0.0)
    return angle, softness


def _dome(prim, time, L, diag: Diagnostics, world_from_dome: np.ndarray) -> dict:
    asset = _input(prim, "texture:file", time)
    path = asset.resolvedPath or asset.path if asset is not None else ""
    uniform = {"radiance": L, "sh_radiance": _sh_tuple(uniform_sh(L))}
    if not path:
        return uniform
    rotation = np.ascontiguousarray(np.asarray(world_from_dome, np.float64)[:3, :3])
    projected = _image_sh(path, _stamp(path), rotation.tobytes())
    if projected is None:
        diag.problem(str(prim.GetPath()), "inputs:texture:file",
                     f"cannot read {path!r}", recoverable=True,
                     consequence="uniform colour used")
        return uniform
    sh = projected * L[None, :]
    return {"radiance": mean_radiance(sh), "sh_radiance": _sh_tuple(sh), "texture_file": path,
            "texture_scale": L}


def _sh_tuple(sh: np.ndarray) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in sh)


def _stamp(path: str) -> int | None:
    """The file's modification time (an edited image is read again); None inside a USDZ."""
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        return None


@functools.lru_cache(maxsize=8)
def _latlong_rgb(path: str, stamp: int | None) -> np.ndarray | None:
    """A lat-long image's linear RGB, rows top first, or None when it cannot be read.
    Decoded as the forward pass decodes textures (texture_image.py: package paths inside a
    USDZ, sRGB 8-bit images linearised), at most ``DOME_AVERAGE_SIZE`` texels per side."""
    try:
        rgba = read_texture_image(path, "auto", DOME_AVERAGE_SIZE)
    except (ImportError, OSError, TextureReadError):
        return None
    return rgba[::-1, :, :3]                     # rows come bottom first


@functools.lru_cache(maxsize=32)
def _image_sh(path: str, stamp: int | None, rotation: bytes) -> np.ndarray | None:
    """World-space SH coefficients (9, 3) of a lat-long image turned by ``rotation``
    (3×3, float64 bytes); the decoded image is shared by every rotation."""
    rgb = _latlong_rgb(path, stamp)
    if rgb is None:
        return None
    return project_latlong(rgb, np.frombuffer(rotation, np.float64).reshape(3, 3))
