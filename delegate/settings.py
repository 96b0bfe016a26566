"""Render settings: one frozen dataclass with documented defaults and ``validate()``.

Order of precedence, lowest first (resolved once, in ``delegate.record.resolve_settings``,
never at import time): defaults → ``HDJADE_SET`` environment → the file
(``--renderSettingsPrimPath`` prim) → command-line flags (``-w``, ``--imageHeight``, …,
then ``--set key=value``).
Keys on the command line are camelCase (``cubeFaceSize``), as in USD render settings.
"""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass, field, fields

from .errors import SettingsError
from .lighting.layout import MAX_LIGHTS
from .limits import MAX_IMAGE_SIDE, MIN_IMAGE_SIDE
from .shading.attenuation import ATTENUATION_MODES
from .shading.optics import REFRACTION_MODES
from .translucency.tiers import tier_names

CUBE_TEXEL_MODES = ("irradiance", "radiance")
# The translucency plan (delegate/translucency/plan.py): per prim the cheapest tier whose
# estimated relMSE over the most accurate one stays within the budget; final = the most
# accurate everywhere. Budgets of the presets (errorBudget, given, wins over them):
QUALITY_PRESETS = {"draft": 0.02, "auto": 0.005, "final": 0.0}
TRANSLUCENCY_TIERS = ("auto", *tier_names())   # the plan's, or one for every prim

TRANSLUCENCY_MODELS = ("tsm", "banterle")
# Where the accumulation cube is captured from (passes/accumulate.py): the world bounding-box
# centre; the area-weighted surface centroid; that centroid moved into the medium when it lies
# outside (a torus's hole: the middle of the first chord along the ray towards the light);
# or the centroid weighted by each face's unshadowed irradiance Σ E·max(n·L, 0).
ACCUMULATION_POINTS = ("bbox_centre", "centroid", "centroid_inside", "lit_centroid")
EXR_TYPES = ("half", "float")
# How opaque prims are lit (passes/deferred.py): auto picks deferred when it fits the
# frame; both give the same pixels up to float rounding.
SHADING_MODES = ("auto", "forward", "deferred")
EXR_COMPRESSIONS = ("zip", "piz", "none", "zips", "rle", "dwaa")


@dataclass(frozen=True)
class RenderSettings:
    # --- image -----------------------------------------------------------------
    width: int = 960                 # pixels
    height: int | None = None        # pixels; None = from the camera's aperture aspect
    pixel_samples: int = 2           # supersampling per axis (2 → 4 samples per pixel)
    shading: str = "auto"            # auto | forward | deferred (opaque prims; blended ones
                                     # are always forward): passes/deferred.py
    tile_size: int = 0               # image pixels per tile side; 0 = the largest whose
                                     # supersampled targets fit 256 MiB (render/tiling.py)
    camera_light: bool = True        # headlight when the stage has no lights (usdrecord)
    dome_background: bool = True     # a DomeLight is seen where no prim covers a pixel
                                     # (its lat-long image or colour; alpha 1 there)
    purposes: tuple[str, ...] = ("default", "proxy")  # usdrecord: default + --purposes
    complexity: str = "low"          # low | medium | high | veryhigh (subdivision level)
    # --- shadows ---------------------------------------------------------------
    shadow_map_size: int = 1024      # texels per side of each shadow-map face
    shadow_bias_texels: float = 1.5  # depth bias in shadow texels (slope added in shader)
    shadow_pcf: int = 1              # PCF kernel radius in texels (0 = hard)
    shadow_proxy_triangles: int = 20000  # casters above this draw a decimated proxy into the
                                     # shadow tiles whose texel footprint hides its error
                                     # (passes/shadow.py; 0 = never)
    # --- translucency (Banterle & Chalmers 2006) ---------------------------------
    translucency: bool = True        # False = direct light only
    quality: str = "auto"            # auto | draft | final: the per-prim translucency plan
                                     # (delegate/translucency): each prim gets the cheapest
                                     # tier within errorBudget; final = the most accurate
    error_budget: float = 0.005      # relMSE the plan may add over the most accurate tier
                                     # (draft's is 0.02, final's 0 unless given)
    translucency_tier: str = "auto"  # auto (the plan's, per prim) | opaque | transmission |
                                     # walk | vertex: this tier for every translucent prim
    translucency_model: str = "tsm"  # tsm: translucent shadow maps with a diffusion kernel
                                     # (distant lights; passes/tsm_capture.py) | banterle:
                                     # the seed's SH accumulation for every light
    tsm_size: int = 256              # capture texels per side per light (tsm)
    bounce: bool = True              # one bounce of each light off the opaque surfaces it
                                     # lights, onto every surface (passes/rsm.py)
    rsm_size: int = 256              # texels per side of each light's reflective shadow map
    dome_samples: int = 8            # tsm: a DomeLight as this many shadowed directional
                                     # lights (median cut; a power of two ≤ 32; 0 = its SH
                                     # alone, unshadowed: lighting/dome_samples.py)
    tsm_single_scatter: bool = True  # tsm: add single scattering along the view ray where
                                     # the surface term is off (Jensen 2001's L⁽¹⁾)
    tsm_vertex_glow: str = "auto"    # tsm: auto = gather the glow at the vertices of meshes
                                     # dense enough for it (passes/tsm_vertex_glow.py) | off
    tsm_glow_bounce: bool = True     # tsm at vertices: the glow of the surfaces facing away
                                     # from the light lights other parts (one bounce)
    cube_face_size: int = 64         # N: texels per side of each accumulation cube face
    sh_order: int = 2                # 1 → 4 coefficients used, 2 → 9
    attenuation: str = "diffusion"   # σ2 mapping: paper (σ_a) | sigma_t | sigma_tr | diffusion
                                     # (diffusion measured closest across object sizes
                                     # 1–20 mm: docs_accuracy_section.md)
    refraction: str = "enter"        # off | enter (η=1/ior) | paper (η=ior, TIR handled)
    accumulation_point: str = "bbox_centre"  # x_a of the cube capture: bbox_centre |
                                     # centroid | centroid_inside | lit_centroid
    proxy_triangles: int = 5000      # cube pass draws a decimated proxy above this (0 = never)
    translucency_scale: float = 1.0  # global artistic multiplier (1 = the model as measured)
    peeled_thickness: bool = False   # d without the air gaps of concave shapes (an extra
                                     # additive shadow-atlas pass: passes/thickness_peel.py)
    exit_cosine: bool = True         # weight the term by max(−n·L, 0) at the exit point: the
                                     # entry irradiance's cosine (equal at both ends of a
                                     # sphere's chord and of a slab); measured closer
    cube_texel: str = "radiance"     # what a cube texel means: irradiance ((1−F)·E·cos, the
                                     # sketch's literal reading) | radiance (the same ÷ π:
                                     # outgoing diffuse radiance; measured closest, and the
                                     # only one that keeps a back-lit slab's output ≤ input)
    # --- validation and output -------------------------------------------------
    strict: bool = False             # bad prims raise instead of being skipped with a warning
    exr_type: str = "half"           # half | float
    exr_compression: str = "zip"
    # the fields a user gave (flags, file, environment, API): the plan leaves them alone
    explicit: frozenset = field(default=frozenset(), compare=False, repr=False)

    def __post_init__(self):
        given = {f.name for f in fields(self) if f.name != "explicit"
                 and getattr(self, f.name) != f.default}
        if not given <= self.explicit:
            object.__setattr__(self, "explicit", frozenset(self.explicit | given))

    def is_explicit(self, name: str) -> bool:
        return name in self.explicit

    @property
    def plan_budget(self) -> float:
        """The relMSE budget of the translucency plan (final: 0, the most accurate tier)."""
        if self.quality == "final":
            return 0.0
        if self.is_explicit("error_budget"):
            return self.error_budget
        return QUALITY_PRESETS[self.quality]

    def validate(self) -> RenderSettings:
        def need(cond: bool, key: str, msg: str):
            if not cond:
                raise SettingsError(f"render setting {camel_case(key)}: {msg}")

        need(MIN_IMAGE_SIDE <= self.width <= MAX_IMAGE_SIDE, "width",
             f"{self.width} not in [{MIN_IMAGE_SIDE}, {MAX_IMAGE_SIDE}] (the EXR limit)")
        need(self.height is None or MIN_IMAGE_SIDE <= self.height <= MAX_IMAGE_SIDE, "height",
             f"{self.height} not in [{MIN_IMAGE_SIDE}, {MAX_IMAGE_SIDE}] (the EXR limit)")
        need(self.tile_size >= 0, "tile_size", "must be >= 0 (0 = automatic)")
        need(self.shading in SHADING_MODES, "shading",
             f"{self.shading!r} not one of {', '.join(SHADING_MODES)}")
        need(1 <= self.pixel_samples <= 8, "pixel_samples", "must be 1..8")
        need(32 <= self.shadow_map_size <= 8192, "shadow_map_size", "must be 32..8192")
        need(2 <= self.cube_face_size <= 512, "cube_face_size", "must be 2..512")
        need(self.translucency_model in TRANSLUCENCY_MODELS, "translucency_model",
             f"{self.translucency_model!r} not one of {', '.join(TRANSLUCENCY_MODELS)}")
        need(32 <= self.tsm_size <= 2048 and self.tsm_size & (self.tsm_size - 1) == 0,
             "tsm_size", "must be a power of two in 32..2048")
        need(32 <= self.rsm_size <= 2048 and self.rsm_size & (self.rsm_size - 1) == 0,
             "rsm_size", "must be a power of two in 32..2048")
        need(self.dome_samples == 0 or (self.dome_samples <= MAX_LIGHTS
                                        and self.dome_samples & (self.dome_samples - 1) == 0),
             "dome_samples", f"must be 0 or a power of two up to {MAX_LIGHTS}")
        need(self.tsm_vertex_glow in ("auto", "off"), "tsm_vertex_glow", "not one of auto, off")
        need(self.quality in QUALITY_PRESETS, "quality",
             f"{self.quality!r} not one of {', '.join(QUALITY_PRESETS)}")
        need(0.0 <= self.error_budget <= 1.0, "error_budget", "must be in [0, 1] (a relMSE)")
        need(self.translucency_tier in TRANSLUCENCY_TIERS, "translucency_tier",
             f"{self.translucency_tier!r} not one of {', '.join(TRANSLUCENCY_TIERS)}")
        need(self.sh_order in (1, 2), "sh_order", "must be 1 or 2")
        need(self.attenuation in ATTENUATION_MODES, "attenuation",
             f"{self.attenuation!r} not one of {', '.join(ATTENUATION_MODES)}")
        need(self.refraction in REFRACTION_MODES, "refraction",
             f"{self.refraction!r} not one of {', '.join(REFRACTION_MODES)}")
        need(self.exr_type in EXR_TYPES, "exr_type", f"not one of {', '.join(EXR_TYPES)}")
        need(self.exr_compression in EXR_COMPRESSIONS, "exr_compression",
             f"not one of {', '.join(EXR_COMPRESSIONS)}")
        need(self.complexity in ("low", "medium", "high", "veryhigh"), "complexity",
             "must be low, medium, high or veryhigh")
        need(self.proxy_triangles >= 0, "proxy_triangles", "must be >= 0")
        need(self.shadow_proxy_triangles >= 0, "shadow_proxy_triangles", "must be >= 0")
        need(self.shadow_pcf >= 0, "shadow_pcf", "must be >= 0")
        need(self.accumulation_point in ACCUMULATION_POINTS, "accumulation_point",
             f"{self.accumulation_point!r} not one of {', '.join(ACCUMULATION_POINTS)}")
        need(self.cube_texel in CUBE_TEXEL_MODES, "cube_texel",
             f"{self.cube_texel!r} not one of {', '.join(CUBE_TEXEL_MODES)}")
        return self

    def replace(self, **changes) -> RenderSettings:
        explicit = self.explicit | {k for k in changes if k != "explicit"}
        return dataclasses.replace(self, **changes, explicit=frozenset(explicit)).validate()

    def with_overrides(self, pairs: dict[str, str]) -> RenderSettings:
        """Apply ``{camelCaseKey: text}`` overrides (from ``--set``) with type coercion."""
        return self.replace(**self.coerce(pairs))

    @classmethod
    def coerce(cls, pairs: dict[str, str]) -> dict:
        """``{camelCaseKey: text}`` → ``{field_name: typed value}`` (not yet validated);
        an unknown key or a value of the wrong type raises SettingsError naming it."""
        public = [f for f in fields(cls) if f.name != "explicit"]
        by_key = {camel_case(f.name): f for f in public}
        by_key.update({f.name: f for f in public})
        changes = {}
        for key, text in pairs.items():
            f = by_key.get(key)
            if f is None:
                import difflib
                names = sorted(camel_case(f.name) for f in public)
                close = difflib.get_close_matches(str(key), names, n=3, cutoff=0.6)
                hint = f"did you mean {', '.join(close)}?" if close else \
                    f"known: {', '.join(names[:12])}, … ({len(names)} in all: RenderSettings, " \
                    "delegate/settings.py)"
                raise SettingsError(f"unknown render setting {str(key)[:64]!r} ({hint})")
            changes[f.name] = _coerce(f, text)
        return changes

    def as_dict(self) -> dict:
        return {camel_case(f.name): getattr(self, f.name) for f in fields(self)
                if f.name != "explicit"}


def camel_case(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(p.title() for p in rest)


def _coerce(f: dataclasses.Field, text: str):
    default = f.default
    try:
        if isinstance(default, bool):
            if text.lower() in ("1", "true", "on", "yes"):
                return True
            if text.lower() in ("0", "false", "off", "no"):
                return False
            raise ValueError(text)
        if isinstance(default, int) or f.name == "height":
            return None if text.lower() in ("none", "auto") else int(text)
        if isinstance(default, float):
            return float(text)
        if isinstance(default, tuple):
            return tuple(p for p in re.split(r"[,\s]+", text) if p)
        return text
    except ValueError as e:
        raise SettingsError(f"render setting {camel_case(f.name)}: bad value {text!r}") from e


def parse_set_args(items: list[str]) -> dict[str, str]:
    """``["cubeFaceSize=32", ...]`` → ``{"cubeFaceSize": "32"}``; errors name the item."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SettingsError(f"--set {item!r}: expected key=value")
        out[key.strip()] = value.strip()
    return out


def env_overrides(environ=None) -> dict[str, str]:
    """``HDJADE_SET="cubeFaceSize=32;attenuation=paper"`` → overrides."""
    text = (environ if environ is not None else os.environ).get("HDJADE_SET", "")
    return parse_set_args([p for p in text.split(";") if p.strip()])
