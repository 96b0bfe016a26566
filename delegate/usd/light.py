"""UsdLux lights → :class:`LightData`, in the UsdLux schema's units: the radiance
L = intensity · 2^exposure · color, divided by the emitter's area under ``normalize``;
light sizes follow the light's transform. Each type's inputs and how they become LightData
fields are its registry entry's (``delegate/lighting/kinds.py``).
Units per light type: docs/model.md § delegate/usd/light.py.
"""

from __future__ import annotations

import functools
import os

import numpy as np
from pxr import UsdLux

from ..io.texture_image import TextureReadError, read_texture_image
from ..lighting.dome_samples import median_cut, uniform_leaves
from ..lighting.kinds import USD_LIGHT_TYPES, LightScale
from ..shading.dome import mean_radiance, project_latlong, uniform_sh
from ..snapshot import LightData
from .diagnostics import Diagnostics

LIGHT_TYPES = {name: kind.light_type for name, kind in USD_LIGHT_TYPES.items()}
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
    kind = USD_LIGHT_TYPES[prim.GetTypeName()]
    api = UsdLux.LightAPI(prim)
    radiance = base_radiance(prim, time)
    normalize = bool(api.GetNormalizeAttr().Get(time))
    if kind.ambient:
        fields = _dome(prim, time, radiance, diag, world_from_light)
    else:
        values = {name: _attribute(prim, name, time, default)
                  for name, default in kind.inputs.items()}
        fields = kind.derive(values, radiance, normalize, LightScale.of(world_from_light))
    cone_angle, softness = _cone(prim, time)
    return LightData(
        str(prim.GetPath()), kind.light_type, world_from_light,
        color=tuple(float(c) for c in api.GetColorAttr().Get(time)),
        cone_angle=cone_angle, cone_softness=softness,
        shadow=bool(_input(prim, "shadow:enable", time, True)),
        diffuse=float(api.GetDiffuseAttr().Get(time)),
        specular=float(api.GetSpecularAttr().Get(time)), normalize=normalize,
        **{k: (tuple(float(x) for x in v) if isinstance(v, np.ndarray) else v)
           for k, v in fields.items()})


def _attribute(prim, name: str, time, default):
    attr = prim.GetAttribute(name)
    value = attr.Get(time) if attr else None
    return default if value is None else value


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
    rotation = np.ascontiguousarray(np.asarray(world_from_dome, np.float64)[:3, :3])
    uniform = {"radiance": L, "sh_radiance": _sh_tuple(uniform_sh(L)),
               "samples": _sh_tuple(uniform_leaves(L))}
    if not path:
        return uniform
    projected = _image_sh(path, _stamp(path), rotation.tobytes())
    if projected is None:
        diag.problem(str(prim.GetPath()), "inputs:texture:file",
                     f"cannot read {path!r}", recoverable=True,
                     consequence="uniform colour used")
        return uniform
    sh = projected * L[None, :]
    leaves = _image_leaves(path, _stamp(path), rotation.tobytes()) * np.r_[np.ones(3), L, 1.0]
    return {"radiance": mean_radiance(sh), "sh_radiance": _sh_tuple(sh), "texture_file": path,
            "texture_scale": L, "samples": _sh_tuple(leaves)}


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
def _image_leaves(path: str, stamp: int | None, rotation: bytes) -> np.ndarray:
    """The median cut's leaves of a lat-long image turned by ``rotation`` (the image is
    readable: ``_image_sh`` read it first)."""
    return median_cut(_latlong_rgb(path, stamp), np.frombuffer(rotation, np.float64).reshape(3, 3))


@functools.lru_cache(maxsize=32)
def _image_sh(path: str, stamp: int | None, rotation: bytes) -> np.ndarray | None:
    """World-space SH coefficients (9, 3) of a lat-long image turned by ``rotation``
    (3×3, float64 bytes); the decoded image is shared by every rotation."""
    rgb = _latlong_rgb(path, stamp)
    if rgb is None:
        return None
    return project_latlong(rgb, np.frombuffer(rotation, np.float64).reshape(3, 3))
