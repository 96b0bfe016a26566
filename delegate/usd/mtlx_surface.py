"""MaterialX surface shaders → :class:`PreviewSurfaceData` (+ :class:`TranslucentData`).

Supported: ``ND_standard_surface_surfaceshader``, ``ND_open_pbr_surface_surfaceshader``
(renamed to standard_surface's inputs) and ``ND_UsdPreviewSurface_surfaceshader``.
standard_surface → preview follows MaterialX's own translation graph, plus the specular
workflow and a transmission opacity (``TRANSMISSION_OPACITY``: a rasterizer cannot
refract). The mapping: docs/model.md § MaterialX and OpenPBR looks (and its module notes).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..shading.subsurface import medium_from_albedo
from ..snapshot import PreviewSurfaceData, TranslucentData
from .mtlx_graph import Const, Primvar, Texture, UnsupportedNode, evaluate
from .schema import PREVIEW_INPUTS

OPEN_PBR_SURFACE = "ND_open_pbr_surface_surfaceshader"
PREVIEW_SURFACE = "ND_UsdPreviewSurface_surfaceshader"
DISPLAY_COLOR = "displayColor"
TRANSMISSION_OPACITY = 0.25      # opacity of a fully transmissive surface (see above)
# OpenPBR input → the standard_surface input it translates to (open_pbr_to_standard_surface)
OPEN_PBR_NAMES = {
    "base": "base_weight", "base_color": "base_color", "metalness": "base_metalness",
    "specular": "specular_weight", "specular_color": "specular_color",
    "specular_roughness": "specular_roughness", "specular_IOR": "specular_ior",
    "transmission": "transmission_weight", "subsurface": "subsurface_weight",
    "subsurface_color": "subsurface_color", "subsurface_scale": "subsurface_radius",
    "subsurface_radius": "subsurface_radius_scale",
    "subsurface_anisotropy": "subsurface_scatter_anisotropy", "coat": "coat_weight",
    "coat_color": "coat_color", "emission": "emission_luminance",
    "emission_color": "emission_color", "opacity": "geometry_opacity",
    "normal": "geometry_normal"}
# ND_UsdPreviewSurface input → (PreviewSurfaceData field, kind); a normal map has no field
PREVIEW_FIELDS = {**PREVIEW_INPUTS, "normal": (None, "normal")}
class _Inputs:
    """Evaluated inputs of one surface node under standard_surface names; an input whose
    network cannot be evaluated is recorded in ``unsupported`` and reads as None."""

    def __init__(self, node, names: dict | None = None):
        self.node, self.names = node, names or {}
        self.unsupported: list[UnsupportedNode] = []

    def get(self, name):
        try:
            return evaluate(self.node, self.names.get(name, name))
        except UnsupportedNode as e:
            self.unsupported.append(e)
            return None

    def const(self, name, fallback):
        """A constant input as a tuple (``fallback`` when it is not a constant)."""
        value = self.get(name)
        if value is not None and not isinstance(value, Const):
            self.unsupported.append(UnsupportedNode(self.node.path, self.node.node_id,
                                                    f"inputs:{name} must be constant here"))
        return value.value if isinstance(value, Const) else fallback

    def scalar(self, name, fallback: float) -> float:
        return float(np.mean(self.const(name, (fallback,))[:3]))

    def rgb(self, name, fallback) -> np.ndarray:
        v = self.const(name, fallback)
        return np.asarray(v * 3 if len(v) == 1 else v[:3], np.float64)


def read_mtlx_surface(node, mm_per_unit: float):
    """(PreviewSurfaceData, TranslucentData or None, [UnsupportedNode]) of a surface node
    whose ``node_id`` is one of the ``materialx`` model's (shading/materials.py)."""
    if node.node_id == PREVIEW_SURFACE:
        return _preview(_Inputs(node))
    inputs = _Inputs(node, OPEN_PBR_NAMES if node.node_id == OPEN_PBR_SURFACE else None)
    surface, diffuse = _standard(inputs)
    translucent = _subsurface(inputs, diffuse, mm_per_unit)
    return surface, translucent, inputs.unsupported


def _standard(p: _Inputs) -> tuple[PreviewSurfaceData, np.ndarray]:
    values, textures = {}, []
    coat = p.scalar("coat", 0.0)
    atten = 1.0 + coat * (p.rgb("coat_color", (1.0,)) - 1.0)
    base, sss = p.scalar("base", 1.0), p.scalar("subsurface", 0.0)
    sss_color = p.rgb("subsurface_color", (1.0,))
    bias = sss * sss_color * atten
    base_color = p.get("base_color")
    diffuse = bias + base * (1 - sss) * atten * (
        np.asarray(base_color.rgb()) if isinstance(base_color, Const) else 0.8)
    if isinstance(base_color, Texture):
        textures.append(("diffuseColor", _scaled(base_color, base * (1 - sss) * atten, bias)))
    elif isinstance(base_color, Primvar):
        _display_color(p, base_color, values)
    values["diffuse_color"] = tuple(float(c) for c in diffuse)
    for name, field in (("metalness", "metallic"), ("specular_roughness", "roughness")):
        _float_or_texture(p, name, field, values, textures)
    ior = p.scalar("specular_IOR", 1.5)
    values["ior"] = ior
    _opacity(p, values, textures)
    _emission(p, atten, values, textures)
    _normal(p, textures)
    _specular(p, ior, values)
    return PreviewSurfaceData(**values, textures=tuple(textures)), diffuse


def _scaled(texture: Texture, scale, bias=0.0):
    k = np.ones(4)
    k[:3] = np.broadcast_to(scale, (3,))
    b = np.zeros(4)
    b[:3] = np.broadcast_to(bias, (3,))
    data = texture.data
    return dataclasses.replace(data, scale=tuple(float(x) for x in np.asarray(data.scale) * k),
                               bias=tuple(float(x) for x in np.asarray(data.bias) * k + b))


def _display_color(p: _Inputs, primvar: Primvar, values: dict):
    if primvar.name == DISPLAY_COLOR:
        values["diffuse_from_display_color"] = True
    else:
        p.unsupported.append(UnsupportedNode(p.node.path, p.node.node_id,
                                             f"primvar {primvar.name!r} (only displayColor is drawn)"))


def _float_or_texture(p, name, field, values, textures, preview_name=None):
    value = p.get(name)
    if isinstance(value, Texture):
        textures.append((preview_name or {"metallic": "metallic", "roughness": "roughness",
                                          "opacity": "opacity"}[field], value.data))
    elif isinstance(value, Const):
        values[field] = value.scalar()


def _opacity(p, values, textures):
    _float_or_texture(p, "opacity", "opacity", values, textures)
    fade = 1.0 - (1.0 - TRANSMISSION_OPACITY) * p.scalar("transmission", 0.0)
    values["opacity"] = values.get("opacity", 1.0) * fade


def _emission(p, atten, values, textures):
    weight, color = p.get("emission"), p.get("emission_color")
    w = weight.scalar() if isinstance(weight, Const) else 0.0
    if isinstance(color, Texture) and w > 0:
        textures.append(("emissiveColor", _scaled(color, w * atten)))
    elif isinstance(color, Const):
        values["emissive_color"] = tuple(float(c) for c in w * atten * np.asarray(color.rgb()))


def _normal(p, textures):
    value = p.get("normal")
    if isinstance(value, Texture):
        textures.append(("normal", value.data))


def _specular(p, ior, values):
    tint = p.scalar("specular", 1.0) * p.rgb("specular_color", (1.0,))
    if values.get("metallic", 0.0) == 0.0 and not np.allclose(tint, 1.0):
        f0 = ((ior - 1.0) / (ior + 1.0)) ** 2
        values["use_specular_workflow"] = True
        values["specular_color"] = tuple(float(c) for c in tint * f0)


def _subsurface(p: _Inputs, diffuse, mm_per_unit: float) -> TranslucentData | None:
    weight = p.scalar("subsurface", 0.0)
    if weight <= 0.0:
        return None
    radius = p.rgb("subsurface_radius", (1.0,)) * p.scalar("subsurface_scale", 1.0)
    sigma_s, sigma_a = medium_from_albedo(p.rgb("subsurface_color", (1.0,)), radius,
                                          p.scalar("subsurface_anisotropy", 0.0))
    per_mm = 1.0 / mm_per_unit                  # σ per scene unit → per millimetre
    return TranslucentData(sigma_s=tuple(float(s) for s in sigma_s * per_mm),
                           sigma_a=tuple(float(s) for s in sigma_a * per_mm),
                           ior=p.scalar("specular_IOR", 1.5),
                           diffuse_color=tuple(float(c) for c in np.clip(diffuse, 0, 1)),
                           mm_per_unit=float(mm_per_unit))


def _preview(p: _Inputs):
    values, textures = {}, []
    for name, (field, kind) in PREVIEW_FIELDS.items():
        value = p.get(name)
        if isinstance(value, Texture):
            textures.append((name, value.data))
        elif isinstance(value, Primvar) and name == "diffuseColor":
            _display_color(p, value, values)
        elif isinstance(value, Const) and field is not None:
            values[field] = (value.rgb() if kind == "color" else bool(value.value[0])
                             if kind == "bool" else value.scalar())
    return PreviewSurfaceData(**values, textures=tuple(textures)), None, p.unsupported
