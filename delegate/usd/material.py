"""UsdShade materials → :class:`MaterialData`.

Binding: ``ComputeBoundMaterial`` (direct and collection bindings) for purpose ``full``
(which falls back to all-purpose), then ``preview``. Render contexts: ``jade``
(``outputs:jade:surface``), ``mtlx`` (MaterialX networks: mtlx_surface.py), universal
(``outputs:surface``); see :func:`read_material`.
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

import dataclasses
import importlib
from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdShade

from ..shading.materials import MaterialModel, model_for_id
from ..shading.medium import surface_albedo
from ..snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from .diagnostics import Diagnostics
from .material_values import JADE_BOUNDS, PREVIEW_BOUNDS, checked
from .schema import (
    COLOR_SOURCES,
    JADE_RENDER_CONTEXT,
    PREVIEW_INPUTS,
    jade_defaults,
)
from .texture_network import read_texture, source_of

UV_TEXTURE_ID = "UsdUVTexture"
PRIMVAR_READER_PREFIX = "UsdPrimvarReader"
MM_PER_METER = 1000.0
MATERIALX_NODE_PREFIX = "ND_"          # MaterialX node definitions (ND_standard_surface_...)
MTLX_RENDER_CONTEXT = "mtlx"
# inputs a UsdUVTexture may drive in the forward pass (normal: tangent-space normal map)
TEXTURED_INPUTS = ("diffuseColor", "emissiveColor", "roughness", "metallic", "opacity", "normal")


@dataclass
class ReadContext:
    """What every model's reader (``shading/materials.py``: ``reader(shader, ctx)``) is
    given: the time, the stage's millimetres per unit, the material's path for messages,
    the diagnostics, the inputs left unread (``textured``) and whether a universal preview
    surface stands behind a MaterialX one (``has_fallback``)."""

    time: object
    mm_per_unit: float
    path: str = ""
    diag: Diagnostics | None = None
    textured: list = field(default_factory=list)
    has_fallback: bool = False


def _model(shader, gives: str) -> MaterialModel | None:
    sdr_id = _shader_id(shader) if isinstance(shader, UsdShade.Shader) else shader.node_id
    model = model_for_id(sdr_id)
    return model if model is not None and model.gives == gives else None


def _read(model: MaterialModel, shader, ctx: ReadContext):
    module, name = model.reader.split(":")
    return getattr(importlib.import_module(module), name)(shader, ctx)


def bound_material_path(prim, inputs=None) -> str | None:
    """Path of the material bound to ``prim`` (purpose full, then preview), or None. A
    direct binding to a material defined only in a referenced .mtlx document (a prim
    usd-core cannot compose) keeps its path: read_material_path reads the document
    (``inputs``: the InputPolicy its files are checked by)."""
    api = UsdShade.MaterialBindingAPI(prim)
    missing = []
    for purpose in (UsdShade.Tokens.full, UsdShade.Tokens.preview):
        material, rel = api.ComputeBoundMaterial(purpose)
        if material and material.GetPrim().IsValid():
            return str(material.GetPath())
        missing += [str(t) for t in (rel.GetTargets() if rel else [])]
    if missing:
        from .inputs import ANYWHERE
        from .mtlx_document import find_mtlx_material
    for target in missing:               # the binding that won points at a missing prim
        if find_mtlx_material(prim.GetStage(), target, inputs or ANYWHERE) is not None:
            return target
    return None


def material_might_vary(material_prim) -> bool:
    """True when any attribute in the material's subtree has time samples."""
    return bool(material_prim) and any(
        attr.ValueMightBeTimeVarying()
        for prim in Usd.PrimRange(material_prim) for attr in prim.GetAttributes())


def read_material_path(stage, path: str, time, meters_per_unit: float,
                       diag: Diagnostics, inputs=None) -> MaterialData | None:
    """The material at ``path``: a UsdShade Material, or one from a referenced .mtlx
    document (mtlx_document.py, its files checked by ``inputs``); None when neither
    exists."""
    prim = stage.GetPrimAtPath(path)
    if prim:
        return read_material(prim, time, meters_per_unit, diag)
    from .inputs import ANYWHERE
    from .mtlx_document import find_mtlx_material, surface_node
    ref = find_mtlx_material(stage, path, inputs or ANYWHERE)
    node = surface_node(ref) if ref is not None else None
    if node is None:
        return None
    look = _mtlx_look(node, ReadContext(time, meters_per_unit * MM_PER_METER, path, diag))
    if look is None:
        return MaterialData(path, PreviewSurfaceData(diffuse_from_display_color=True))
    return MaterialData(path, *look)


def read_material(material_prim, time, meters_per_unit: float, diag: Diagnostics) -> MaterialData:
    """Render contexts in order ``jade``, ``mtlx``, universal: the translucency comes from
    the first that has one (a JadeTranslucent node, a MaterialX surface with subsurface),
    the surface from the MaterialX network, else the universal UsdPreviewSurface, else the
    jade node's diffuseColor, else displayColor (one warning)."""
    material = UsdShade.Material(material_prim)
    path = str(material_prim.GetPath())
    jade = material.ComputeSurfaceSource(JADE_RENDER_CONTEXT)[0]
    mtlx = _own_surface(material, MTLX_RENDER_CONTEXT)
    universal = material.ComputeSurfaceSource(UsdShade.Tokens.universalRenderContext)[0]
    if not _shader_id(mtlx) and (_shader_id(universal) or "").startswith(MATERIALX_NODE_PREFIX):
        mtlx = universal                      # an ND_ surface on the universal output
    preview = _model(universal, "surface")
    ctx = ReadContext(time, meters_per_unit * MM_PER_METER, path, diag,
                      has_fallback=preview is not None)
    look = None
    if _shader_id(mtlx):
        from .mtlx_graph import UsdNode
        look = _mtlx_look(UsdNode(mtlx, time), ctx)
    translucent = None
    for shader in (jade, universal):          # the jade context's own node first
        model = _model(shader, "translucent")
        if model is not None:
            translucent = _read(model, shader, ctx)
            break
        if shader is jade and look is not None and look[1] is not None:
            translucent = look[1]
            break
    if look is not None:
        surface = look[0]
    elif preview is not None:
        surface = _read(preview, universal, ctx)
    elif translucent is not None:
        surface = PreviewSurfaceData(diffuse_color=translucent.diffuse_color)
    else:
        surface = PreviewSurfaceData(diffuse_from_display_color=True)
        if not _shader_id(mtlx):
            _warn_unreadable_surface(material, universal or jade, path, diag)
    if ctx.textured:
        diag.warn(f"<{path}>: unsupported shading networks on inputs {', '.join(ctx.textured)}; "
                  "texture fallback or displayColor used")
    return MaterialData(path, surface, translucent)


def _mtlx_look(node, ctx: ReadContext):
    """(surface, translucent or None) of a MaterialX surface node, or None when the
    preview fallback is drawn instead: an unknown surface, or (with a universal preview
    surface to fall back to) a network with an unsupported node — one warning each."""
    model = _model(node, "look")
    fallback = "the UsdPreviewSurface fallback" if ctx.has_fallback else "displayColor"
    if model is None:
        ctx.diag.warn(f"<{ctx.path}>: MaterialX surface <{node.path}> ({node.node_id}) is not "
                      f"supported; {fallback} drawn")
        return None
    return _read(model, node, ctx)


def read_mtlx_look(node, ctx: ReadContext):
    """The ``materialx`` model's reader: a supported MaterialX surface node."""
    from .mtlx_surface import read_mtlx_surface
    path, diag, has_fallback = ctx.path, ctx.diag, ctx.has_fallback
    fallback = "the UsdPreviewSurface fallback" if has_fallback else "displayColor"
    surface, translucent, unsupported = read_mtlx_surface(node, ctx.mm_per_unit)
    if node.notes:
        diag.warn(f"<{path}>: {'; '.join(node.notes)}; the image default used")
    if unsupported:
        first = unsupported[0]
        more = f" (and {len(unsupported) - 1} more)" if len(unsupported) > 1 else ""
        use = fallback if has_fallback else "those inputs at their defaults"
        diag.warn(f"<{path}>: MaterialX node {first}{more}; {use} drawn")
        if has_fallback:
            return None
    return surface, translucent


def _warn_unreadable_surface(material, shader, path: str, diag: Diagnostics):
    """One warning for a material drawn with displayColor because its surface is not a
    UsdPreviewSurface/JadeTranslucent/MaterialX surface: an unknown universal shader, or
    only other render contexts (``outputs:ri:surface``)."""
    context = None
    if not shader:
        for output in material.GetSurfaceOutputs():
            name = output.GetBaseName()                     # "ri:surface"
            context = name.rsplit(":", 1)[0] if ":" in name else None
            shader = material.ComputeSurfaceSource(context)[0] if context else None
            if shader:
                break
    if not shader:
        return                                              # no surface at all: intended
    where = f" (render context {context!r} only)" if context else ""
    diag.warn(f"<{path}>: surface shader {_shader_id(shader)!r}{where} is not supported; "
              "displayColor used")


def _own_surface(material, context: str):
    """The shader behind ``outputs:<context>:surface`` itself (ComputeSurfaceSource would
    fall back to the universal output), or None."""
    output = material.GetSurfaceOutput(context)
    if not output or not output.HasConnectedSource():
        return None
    return material.ComputeSurfaceSource(context)[0]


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


def read_preview_surface(shader, ctx: ReadContext) -> PreviewSurfaceData:
    """The ``preview`` model's reader: constant inputs, and UsdUVTexture networks on
    TEXTURED_INPUTS (an unresolved file: its fallback, one warning from read_texture)."""
    time, textured, path, diag = ctx.time, ctx.textured, ctx.path, ctx.diag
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
    for field, (bounds, open_low) in PREVIEW_BOUNDS.items():
        if field in values:
            values[field] = checked(values[field], str(shader.GetPath()), _PREVIEW_NAMES[field],
                                    diag, _PREVIEW_DEFAULTS[field], bounds, open_low)
    return PreviewSurfaceData(**values, textures=tuple(textures))


_PREVIEW_NAMES = {field: name for name, (field, _kind) in PREVIEW_INPUTS.items()}
_PREVIEW_DEFAULTS = {f.name: f.default for f in dataclasses.fields(PreviewSurfaceData)}


def _convert(value, kind):
    if kind == "color":
        return tuple(float(c) for c in list(value)[:3])
    if kind == "bool":
        return bool(value)
    if hasattr(value, "__len__"):        # a float4 texture fallback on a float input
        value = value[0]
    return float(value)


def read_jade_translucent(shader, ctx: ReadContext) -> TranslucentData:
    """The ``jade`` model's reader: the JadeTranslucent inputs (Sdr defaults where not
    authored), checked against their bounds."""
    time, mm_per_unit, textured, path, diag = (ctx.time, ctx.mm_per_unit, ctx.textured,
                                               ctx.path, ctx.diag)
    defaults = jade_defaults()
    values, authored = {}, set()
    for name in defaults:
        value, source = _input_value(shader, name, time)
        if source is not None:
            textured.append(name)
            value = _texture_fallback(source, time)
        if value is not None:
            authored.add(name)
        values[name] = defaults[name] if value is None else value
    for name, (bounds, open_low) in JADE_BOUNDS.items():
        values[name] = checked(values[name], str(shader.GetPath()), name, diag,
                               defaults[name], bounds, open_low)

    def color(v):
        return tuple(float(c) for c in np.asarray(v, np.float64).ravel()[:3])

    source = str(values["colorSource"] or "medium")
    if source not in COLOR_SOURCES:
        if diag is not None:
            diag.problem(path, "inputs:colorSource", f"{source!r} is not one of "
                         f"{', '.join(COLOR_SOURCES)}", recoverable=True,
                         consequence="the medium's colour used")
        source = "medium"
    data = TranslucentData(sigma_s=color(values["sigmaS"]), sigma_a=color(values["sigmaA"]),
                           ior=float(values["ior"]), diffuse_color=color(values["diffuseColor"]),
                           mm_per_unit=float(mm_per_unit), color_source=source)
    if diag is not None and source == "medium" and "diffuseColor" in authored:
        _warn_contradicting_color(data, path, diag)
    return data


# an authored diffuseColor further than this (any channel, linear) from the medium's own
# reflectance is reported: it no longer colours the surface unless colorSource says so
COLOR_CONTRADICTION = 0.05


def _warn_contradicting_color(data: TranslucentData, path: str, diag: Diagnostics):
    medium = surface_albedo(data)
    authored = np.asarray(data.diffuse_color, np.float64)
    if np.max(np.abs(medium - authored)) <= COLOR_CONTRADICTION:
        return

    def fmt(v):
        return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"

    diag.warn(f"<{path}>: JadeTranslucent diffuseColor {fmt(authored)} contradicts the "
              f"medium's own colour {fmt(medium)} (from sigmaS/sigmaA); the surface follows "
              f"the medium. Author inputs:colorSource = \"diffuseColor\" to use diffuseColor")
