"""The material registry (GL-free, pxr-free): one entry per shading model drives its
reader, its data, the uniforms every pass draws it with (:func:`material_uniforms`) and its
Mitsuba export. Adding a model is one entry here plus its readers in ``delegate/usd`` and
its GLSL; an entry's parts: docs/design.md, "Add a material model".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ExportError
from ..snapshot import MaterialData, PreviewSurfaceData, TranslucentData
from .medium import surface_albedo

# GGX α of the ``roughdielectric`` boundary: rough enough that a distant light reaches the
# medium by next-event estimation, smooth enough to look like a polish.
ROUGH_BOUNDARY_ALPHA = 0.1
BOUNDARIES = ("null", "dielectric", "roughdielectric")
# the uniforms the medium passes (capture, vertex glow) take from the packed dict
MEDIUM_UNIFORMS = ("u_sigma_s", "u_sigma_a")


@dataclass(frozen=True)
class MaterialModel:
    name: str
    sdr_ids: tuple[str, ...]
    gives: str                          # surface | translucent | look
    reader: str                         # "module:function" under delegate.usd
    data: type | None = None
    pack: Callable | None = None        # data → uniforms
    mitsuba: Callable | None = None     # (data, boundary, where) → shape entries
    help: str = ""


def _vec(v) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


# --- packers ---------------------------------------------------------------------------
NO_SURFACE = {"u_use_vertex_color": True, "u_diffuse": (1.0, 1.0, 1.0),
              "u_emissive": (0.0, 0.0, 0.0), "u_opacity": 1.0, "u_has_specular": False,
              "u_metallic": 0.0, "u_specular_workflow": False, "u_ior": 1.5,
              "u_roughness": 1.0, "u_specular": (0.0, 0.0, 0.0)}


def _pack_preview(surf: PreviewSurfaceData) -> dict:
    return {"u_use_vertex_color": surf.diffuse_from_display_color,
            "u_diffuse": _vec(surf.diffuse_color), "u_emissive": _vec(surf.emissive_color),
            "u_specular": _vec(surf.specular_color),
            "u_specular_workflow": surf.use_specular_workflow, "u_metallic": surf.metallic,
            "u_roughness": surf.roughness, "u_opacity": surf.opacity, "u_ior": surf.ior,
            "u_has_specular": True}


def _pack_translucent(trans: TranslucentData, surface: dict) -> dict:
    """Over the surface's uniforms: no specular lobe (the boundary's Fresnel is the
    medium's), the medium's own reflectance as the albedo unless colorSource says
    diffuseColor (then the surface's, or the node's when there is no surface)."""
    authored = surface["u_diffuse"] if surface is not NO_SURFACE else _vec(trans.diffuse_color)
    return {"u_has_specular": False, "u_use_vertex_color": False, "u_ior": float(trans.ior),
            "u_medium_surface": trans.medium_surface,
            "u_diffuse": _vec(surface_albedo(trans)) if trans.medium_surface else authored,
            "u_sigma_s": _vec(trans.sigma_s_scene), "u_sigma_a": _vec(trans.sigma_a_scene)}


def medium_uniforms(trans: TranslucentData) -> dict:
    """The medium's share of the packing (what the capture and the vertex glow read)."""
    packed = model_for_data(trans).pack(trans, NO_SURFACE)
    return {k: packed[k] for k in MEDIUM_UNIFORMS}


def material_uniforms(material: MaterialData | None) -> dict:
    """The one packing of a bound material every pass draws it with."""
    surf = material.surface if material is not None else None
    trans = material.translucent if material is not None else None
    u = dict(NO_SURFACE) if surf is None else model_for_data(surf).pack(surf)
    u["u_medium_surface"] = False
    if trans is not None:
        u.update(model_for_data(trans).pack(trans, NO_SURFACE if surf is None else u))
    return u


# --- Mitsuba export ----------------------------------------------------------------------
def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(x) for x in v]}


def _preview_mitsuba(surf: PreviewSurfaceData, boundary: str, where: str) -> dict:
    if surf.texture("diffuseColor") is not None:
        raise ExportError(f"{where} has a diffuseColor texture; textured surfaces are not "
                          "exported")
    return {"bsdf": {"type": "diffuse", "reflectance": _rgb(surf.diffuse_color)}}


def export_medium(trans: TranslucentData) -> dict:
    """Homogeneous medium; RGB values must lie in [0, 1], so σ_t is passed normalised by
    its largest channel with the magnitude in ``scale`` (per scene unit)."""
    sigma_s = trans.sigma_s_scene
    sigma_t = sigma_s + trans.sigma_a_scene
    scale = float(sigma_t.max())
    if scale <= 0.0:
        return {"type": "homogeneous", "sigma_t": _rgb((0, 0, 0)), "albedo": _rgb((0, 0, 0)),
                "scale": 1.0}
    albedo = np.where(sigma_t > 0, sigma_s / np.where(sigma_t > 0, sigma_t, 1.0), 0.0)
    return {"type": "homogeneous", "sigma_t": _rgb(sigma_t / scale), "albedo": _rgb(albedo),
            "scale": scale, "phase": {"type": "isotropic"}}


def _boundary_bsdf(kind: str, ior: float) -> dict:
    if kind == "null":
        return {"type": "null"}
    if kind == "dielectric":
        return {"type": "dielectric", "int_ior": float(ior), "ext_ior": 1.0}
    return {"type": "roughdielectric", "int_ior": float(ior), "ext_ior": 1.0,
            "distribution": "ggx", "alpha": ROUGH_BOUNDARY_ALPHA}


def _translucent_mitsuba(trans: TranslucentData, boundary: str, where: str) -> dict:
    return {"bsdf": _boundary_bsdf(boundary, trans.ior), "interior": export_medium(trans)}


def export_material(material: MaterialData | None, boundary: str, prim_path: str) -> dict:
    """A shape's ``bsdf`` (+ ``interior`` medium) entries: the translucent part's model
    when there is one (the medium is what the path tracer sees), else the surface's."""
    if material is None:
        return {"bsdf": {"type": "diffuse", "reflectance": _rgb((0.5, 0.5, 0.5))}}
    part = material.translucent if material.translucent is not None else material.surface
    return model_for_data(part).mitsuba(part, boundary, f"<{prim_path}>: {material.prim_path}")


# --- the registry --------------------------------------------------------------------
MATERIAL_MODELS: tuple[MaterialModel, ...] = (
    MaterialModel("preview", ("UsdPreviewSurface",), "surface",
                  "delegate.usd.material:read_preview_surface", PreviewSurfaceData,
                  _pack_preview, _preview_mitsuba,
                  "UsdPreviewSurface: Lambert + GGX, metallic or specular workflow, "
                  "UsdUVTexture on diffuse/emissive/roughness/metallic/opacity/normal"),
    MaterialModel("jade", ("JadeTranslucent",), "translucent",
                  "delegate.usd.material:read_jade_translucent", TranslucentData,
                  _pack_translucent, _translucent_mitsuba,
                  "our translucent schema: σs, σa per mm, ior, colorSource"),
    MaterialModel("materialx", ("ND_standard_surface_surfaceshader",
                                "ND_open_pbr_surface_surfaceshader",
                                "ND_UsdPreviewSurface_surfaceshader"), "look",
                  "delegate.usd.material:read_mtlx_look",
                  help="a MaterialX surface: its base as a preview surface, its subsurface "
                       "(colour and radius) as a medium"),
)
_BY_ID = {sdr_id: m for m in MATERIAL_MODELS for sdr_id in m.sdr_ids}
_BY_DATA = {m.data: m for m in MATERIAL_MODELS if m.data is not None}


def model_for_id(sdr_id: str | None) -> MaterialModel | None:
    return _BY_ID.get(sdr_id) if sdr_id else None


def model_for_data(data) -> MaterialModel:
    return _BY_DATA[type(data)]


def sdr_ids(gives: str) -> tuple[str, ...]:
    return tuple(i for m in MATERIAL_MODELS if m.gives == gives for i in m.sdr_ids)
