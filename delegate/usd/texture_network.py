"""UsdPreviewSurface texture networks → :class:`~delegate.snapshot.TextureData`.

Reads ``UsdUVTexture`` (file, wrapS/T, scale, bias, fallback, sourceColorSpace, the
connected output channel) and its ``st`` chain: ``UsdTransform2d`` (scale, rotation,
translation) over a ``UsdPrimvarReader_float2/3`` (``varname``, through interface inputs).
Values follow connections to their producing attributes (material interface inputs).
An unresolved file gives None plus one warning; the caller then uses the fallback.
"""

from __future__ import annotations

from pxr import UsdShade

from ..snapshot import RGB_CHANNELS, TEXTURE_CHANNELS, TextureData
from .diagnostics import Diagnostics

UV_TEXTURE_ID = "UsdUVTexture"
TRANSFORM_2D_ID = "UsdTransform2d"
PRIMVAR_READER_PREFIX = "UsdPrimvarReader"
WRAP_MODES = ("repeat", "clamp", "mirror", "black")
DEFAULT_WRAP = "repeat"          # UsdUVTexture's "useMetadata" without metadata
COLOR_SPACES = {"sRGB": "sRGB", "raw": "raw", "auto": "auto"}


def shader_id(shader) -> str | None:
    return shader.GetShaderId() if shader and shader.GetPrim().IsValid() else None


def source_of(shader, name: str):
    """(value, source shader, source output name) of ``inputs:name``."""
    inp = shader.GetInput(name)
    if not inp:
        return None, None, None
    attrs = inp.GetValueProducingAttributes(False)
    if not attrs:
        return None, None, None
    attr = attrs[0]
    if UsdShade.Output.IsOutput(attr):
        return None, UsdShade.Shader(attr.GetPrim()), UsdShade.Output(attr).GetBaseName()
    return attr.Get(), None, None


def _value(shader, name, time, default):
    inp = shader.GetInput(name)
    if not inp:
        return default
    attrs = inp.GetValueProducingAttributes(False)
    if not attrs or UsdShade.Output.IsOutput(attrs[0]):
        return default
    value = attrs[0].Get(time)
    return default if value is None else value


def _vec4(value, default) -> tuple[float, float, float, float]:
    if value is None:
        return default
    vals = [float(v) for v in (value if hasattr(value, "__len__") else [value] * 4)]
    return tuple((vals + list(default[len(vals):]))[:4])


def read_texture(texture, output: str, time, material_path: str, input_name: str,
                 diag: Diagnostics) -> TextureData | None:
    """TextureData for ``texture`` (a UsdUVTexture) feeding ``input_name`` through its
    ``output``; None (one warning) when the file does not resolve."""
    asset = _value(texture, "file", time, None)
    resolved = (asset.resolvedPath if asset is not None else "") or ""
    if not resolved:
        authored = asset.path if asset is not None else ""
        if not authored:          # @@: no image authored, the fallback is the intent
            return None
        diag.warn(f"<{material_path}>: inputs:{input_name} texture {authored!r} not found; "
                  "fallback used")
        return None
    wrap = [str(_value(texture, n, time, DEFAULT_WRAP)) for n in ("wrapS", "wrapT")]
    uv_primvar, uv_transform = _st_chain(texture, time)
    return TextureData(
        file=resolved,
        wrap_s=wrap[0] if wrap[0] in WRAP_MODES else DEFAULT_WRAP,
        wrap_t=wrap[1] if wrap[1] in WRAP_MODES else DEFAULT_WRAP,
        scale=_vec4(_value(texture, "scale", time, None), (1.0, 1.0, 1.0, 1.0)),
        bias=_vec4(_value(texture, "bias", time, None), (0.0, 0.0, 0.0, 0.0)),
        fallback=_vec4(_value(texture, "fallback", time, None), (0.0, 0.0, 0.0, 1.0)),
        color_space=COLOR_SPACES.get(str(_value(texture, "sourceColorSpace", time, "auto")),
                                     "auto"),
        channel=TEXTURE_CHANNELS.get(output, RGB_CHANNELS),
        uv_primvar=uv_primvar, uv_transform=uv_transform)


def _st_chain(texture, time) -> tuple[str, tuple]:
    """(primvar name, UsdTransform2d terms) feeding the texture's ``inputs:st``."""
    transform = (1.0, 1.0, 0.0, 0.0, 0.0)
    _, source, _ = source_of(texture, "st")
    if shader_id(source) == TRANSFORM_2D_ID:
        sx, sy = _value(source, "scale", time, (1.0, 1.0))
        tx, ty = _value(source, "translation", time, (0.0, 0.0))
        rot = _value(source, "rotation", time, 0.0)
        transform = (float(sx), float(sy), float(rot), float(tx), float(ty))
        _, source, _ = source_of(source, "in")
    if (shader_id(source) or "").startswith(PRIMVAR_READER_PREFIX):
        return str(_value(source, "varname", time, "st")), transform
    return "st", transform
