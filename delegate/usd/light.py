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
* DomeLight: uniform ``radiance = L``; an ``inputs:texture:file`` scales it by the image's
  solid-angle weighted lat-long average colour when OpenImageIO can read it, else it is
  ignored with one warning.
* ShapingAPI ``inputs:shaping:cone:angle`` (half-angle, degrees) and ``cone:softness``;
  ShadowAPI ``inputs:shadow:enable``; ``inputs:diffuse`` / ``inputs:specular`` multipliers.
Light sizes are taken as authored (the transform's scale is not applied to them).
"""

from __future__ import annotations

import math

import numpy as np
from pxr import UsdLux

from ..io.texture_image import TextureReadError, read_texture_image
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
    fields = _shape_terms(kind, prim, time, radiance, normalize, diag)
    cone_angle, softness = _cone(prim, time)
    return LightData(
        str(prim.GetPath()), kind, world_from_light,
        color=tuple(float(c) for c in api.GetColorAttr().Get(time)),
        cone_angle=cone_angle, cone_softness=softness,
        shadow=bool(_input(prim, "shadow:enable", time, True)),
        diffuse=float(api.GetDiffuseAttr().Get(time)),
        specular=float(api.GetSpecularAttr().Get(time)),
        **{k: (tuple(float(x) for x in v) if isinstance(v, np.ndarray) else v)
           for k, v in fields.items()})


def _shape_terms(kind, prim, time, L, normalize, diag) -> dict:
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
    return {"radiance": L * _dome_texture_scale(prim, time, diag)}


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


def _dome_texture_scale(prim, time, diag: Diagnostics) -> np.ndarray:
    asset = _input(prim, "texture:file", time)
    path = asset.resolvedPath or asset.path if asset is not None else ""
    if not path:
        return np.ones(3)
    mean = _image_mean_rgb(path)
    if mean is None:
        diag.problem(str(prim.GetPath()), "inputs:texture:file",
                     f"cannot read {path!r}", recoverable=True,
                     consequence="uniform colour used")
        return np.ones(3)
    return mean


def _image_mean_rgb(path: str) -> np.ndarray | None:
    """Average linear RGB of a lat-long image, or None when it cannot be read. Decoded as
    the forward pass decodes textures (texture_image.py: package paths inside a USDZ, sRGB
    8-bit images linearised), at most ``DOME_AVERAGE_SIZE`` texels per side."""
    try:
        rgba = read_texture_image(path, "auto", DOME_AVERAGE_SIZE)
    except (ImportError, OSError, TextureReadError):
        return None
    rgb = rgba[..., :3].astype(np.float64)
    rows = rgb.shape[0]
    # lat-long rows cover solid angle ∝ sin(polar angle): weight them so the mean is
    # the average radiance over the sphere, not over the image
    weight = np.sin((np.arange(rows) + 0.5) / rows * np.pi)
    row_mean = rgb.mean(axis=1)
    return (row_mean * weight[:, None]).sum(axis=0) / weight.sum()
