"""UsdShade materials → :class:`MaterialData`.

Binding: ``ComputeBoundMaterial`` (direct and collection bindings) for purpose ``full``
(which falls back to all-purpose), then ``preview``. Surface resolution: the ``jade``
render context (``outputs:jade:surface``) first, then the universal ``outputs:surface``.
A JadeTranslucent node there gives ``translucent`` (coefficients per mm, ``mm_per_unit
= metersPerUnit · 1000``, missing inputs from the Sdr definition); ``surface`` comes from a
universal UsdPreviewSurface when there is one, else from the jade node's diffuseColor.
Input values follow connections to constant values (interface inputs). A UsdUVTexture
on diffuseColor, emissiveColor, roughness, metallic, opacity or normal becomes a
:class:`TextureData` (texture_network.py; sampled in the forward pass). Any other
connected network (a texture on specularColor, an unknown node) gives its authored
``inputs:fallback`` or, for diffuseColor, the mesh displayColor — one warning per material.
"""

from __future__ import annotations

import numpy as np
from pxr import Usd, UsdShade

from ..snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from .diagnostics import Diagnostics
from .schema import JADE_RENDER_CONTEXT, JADE_TRANSLUCENT_ID, jade_defaults
from .texture_network import read_texture, source_of

PREVIEW_SURFACE_ID = "UsdPreviewSurface"
UV_TEXTURE_ID = "UsdUVTexture"
PRIMVAR_READER_PREFIX = "UsdPrimvarReader"
MM_PER_METER = 1000.0
MATERIALX_NODE_PREFIX = "ND_"          # MaterialX node definitions (ND_standard_surface_...)
# UsdPreviewSurface input → (PreviewSurfaceData field, kind)
PREVIEW_INPUTS = {"diffuseColor": ("diffuse_color", "color"),
                  "emissiveColor": ("emissive_color", "color"),
                  "specularColor": ("specular_color", "color"),
                  "useSpecularWorkflow": ("use_specular_workflow", "bool"),
                  "metallic": ("metallic", "float"), "roughness": ("roughness", "float"),
                  "opacity": ("opacity", "float"), "ior": ("ior", "float"),
                  "opacityThreshold": ("opacity_threshold", "float")}
# inputs a UsdUVTexture may drive in the forward pass (normal: tangent-space normal map)
TEXTURED_INPUTS = ("diffuseColor", "emissiveColor", "roughness", "metallic", "opacity", "normal")


def bound_material_path(prim) -> str | None:
    """Path of the material bound to ``prim`` (purpose full, then preview), or None."""
    api = UsdShade.MaterialBindingAPI(prim)
    for purpose in (UsdShade.Tokens.full, UsdShade.Tokens.preview):
        material, _ = api.ComputeBoundMaterial(purpose)
        if material and material.GetPrim().IsValid():
            return str(material.GetPath())
    return None


def material_might_vary(material_prim) -> bool:
    """True when any attribute in the material's subtree has time samples."""
    return any(attr.ValueMightBeTimeVarying()
               for prim in Usd.PrimRange(material_prim) for attr in prim.GetAttributes())


def read_material(material_prim, time, meters_per_unit: float, diag: Diagnostics) -> MaterialData:
    material = UsdShade.Material(material_prim)
    path = str(material_prim.GetPath())
    jade, _, _ = material.ComputeSurfaceSource(JADE_RENDER_CONTEXT)
    universal, _, _ = material.ComputeSurfaceSource(UsdShade.Tokens.universalRenderContext)
    textured: list[str] = []
    translucent = None
    for shader in (jade, universal):
        if _shader_id(shader) == JADE_TRANSLUCENT_ID:
            translucent = _translucent(shader, time, meters_per_unit * MM_PER_METER, textured)
            break
    if _shader_id(universal) == PREVIEW_SURFACE_ID:
        surface = _preview_surface(universal, time, textured, path, diag)
    elif translucent is not None:
        surface = PreviewSurfaceData(diffuse_color=translucent.diffuse_color)
    else:
        surface = PreviewSurfaceData(diffuse_from_display_color=True)
        _warn_unreadable_surface(material, universal or jade, path, diag)
    if textured:
        diag.warn(f"<{path}>: unsupported shading networks on inputs {', '.join(textured)}; "
                  "texture fallback or displayColor used")
    return MaterialData(path, surface, translucent)


def _warn_unreadable_surface(material, shader, path: str, diag: Diagnostics):
    """One warning for a material drawn with displayColor because its surface is not a
    UsdPreviewSurface/JadeTranslucent: an unknown universal shader, or only other render
    contexts (``outputs:mtlx:surface`` → ND_standard_surface_surfaceshader: usd-core has
    no MaterialX reader, so nothing in that network is evaluated)."""
    context = None
    if not shader:
        for output in material.GetSurfaceOutputs():
            name = output.GetBaseName()                     # "mtlx:surface", "ri:surface"
            context = name.rsplit(":", 1)[0] if ":" in name else None
            shader = material.ComputeSurfaceSource(context)[0] if context else None
            if shader:
                break
    if not shader:
        return                                              # no surface at all: intended
    where = f" (render context {context!r} only)" if context else ""
    hint = "; usd-core cannot read MaterialX" if (_shader_id(shader) or "").startswith(
        MATERIALX_NODE_PREFIX) or context == "mtlx" else ""
    diag.warn(f"<{path}>: surface shader {_shader_id(shader)!r}{where} is not supported"
              f"{hint}; displayColor used")


def _shader_id(shader) -> str | None:
    return shader.GetShaderId() if shader and shader.GetPrim().IsValid() else None


def _input_value(shader, name, time):
    """(constant value or None, connected source shader or None) of ``inputs:name``."""
    inp = shader.GetInput(name)
    if not inp:
        return None, None
    attrs = inp.GetValueProducingAttributes(False)
    if not attrs:
        return None, None
    attr = attrs[0]
    if UsdShade.Output.IsOutput(attr):
        return None, UsdShade.Shader(attr.GetPrim())
    return attr.Get(time), None


def _texture_fallback(source, time):
    """An authored UsdUVTexture ``inputs:fallback``, else None."""
    if _shader_id(source) != UV_TEXTURE_ID:
        return None
    fallback = source.GetInput("fallback")
    return fallback.Get(time) if fallback and fallback.GetAttr().HasAuthoredValue() else None


def _preview_surface(shader, time, textured: list[str], path: str,
                     diag: Diagnostics) -> PreviewSurfaceData:
    """Constant inputs, and UsdUVTexture networks on TEXTURED_INPUTS (an unresolved
    file: its fallback, one warning from read_texture)."""
    values, textures = {}, []
    for name in (*PREVIEW_INPUTS, "normal"):
        field, kind = PREVIEW_INPUTS.get(name, (None, None))
        value, source = _input_value(shader, name, time)
        if source is not None:
            if name == "diffuseColor" and (_shader_id(source) or "").startswith(
                    PRIMVAR_READER_PREFIX):
                values["diffuse_from_display_color"] = True
                continue
            texture = None
            if _shader_id(source) == UV_TEXTURE_ID and name in TEXTURED_INPUTS:
                texture = read_texture(source, source_of(shader, name)[2], time, path, name, diag)
            else:
                textured.append(name)
            if texture is not None:
                textures.append((name, texture))
            value = _texture_fallback(source, time)
            if value is None and name == "diffuseColor" and texture is None:
                values["diffuse_from_display_color"] = True
        if value is not None and field is not None:
            values[field] = _convert(value, kind)
    return PreviewSurfaceData(**values, textures=tuple(textures))


def _convert(value, kind):
    if kind == "color":
        return tuple(float(c) for c in list(value)[:3])
    if kind == "bool":
        return bool(value)
    if hasattr(value, "__len__"):        # a float4 texture fallback on a float input
        value = value[0]
    return float(value)


def _translucent(shader, time, mm_per_unit: float, textured: list[str]) -> TranslucentData:
    defaults = jade_defaults()
    values = {}
    for name in defaults:
        value, source = _input_value(shader, name, time)
        if source is not None:
            textured.append(name)
            value = _texture_fallback(source, time)
        values[name] = defaults[name] if value is None else value
    color = lambda v: tuple(float(c) for c in np.asarray(v, np.float64).ravel()[:3])  # noqa: E731
    return TranslucentData(sigma_s=color(values["sigmaS"]), sigma_a=color(values["sigmaA"]),
                           ior=float(values["ior"]), diffuse_color=color(values["diffuseColor"]),
                           mm_per_unit=float(mm_per_unit))
