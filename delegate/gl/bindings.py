"""Every GPU binding point and every constant Python and GLSL share, named once.

The shader loader (``gl/shaders.py``) injects :func:`glsl_defines` into every program, so
GLSL declares ``layout(binding = UNIT_TSM_FLUX) uniform sampler2D u_tsm_flux;`` and Python
binds ``texture.use(Unit.TSM_FLUX)``; no other module picks a unit, a buffer binding or
copies one of these constants. Units are unique across the textures a frame keeps bound
together; the passes that run alone (resolve, SH projection) have their own.
"""

from __future__ import annotations

from enum import IntEnum

from ..lighting.kinds import glsl_light_ids
from ..lighting.layout import MAX_LIGHTS, MAX_SHADOW_TILES
from ..shading.sh import SH_COEFFICIENT_COUNT
from ..translucency.slots import MAX_TSM_SLOTS

MATERIAL_TEXTURE_SLOTS = 6          # UsdPreviewSurface inputs a texture can drive
GBUFFER_UNITS = ("GBUFFER_POSITION", "GBUFFER_NORMAL", "GBUFFER_ALBEDO", "GBUFFER_SPECULAR",
                 "GBUFFER_START")
GBUFFER_ATTACHMENTS = len(GBUFFER_UNITS)


def resolve_unit(attachment: str) -> int:
    """The unit a forward attachment is bound to while resolving (UNIT_RESOLVE_<NAME>)."""
    return int(Unit[f"RESOLVE_{attachment.upper()}"])


class Unit(IntEnum):
    """Texture image units (values may repeat only where the passes using them never
    run together: ``RESOLVE_*``)."""
    SHADOW_ATLAS = 0
    THICKNESS_ATLAS = 1
    MATERIAL_FIRST = 2               # … + MATERIAL_TEXTURE_SLOTS − 1
    TSM_FLUX = 8
    TSM_POSITION = 9
    TSM_BACK_METRIC = 10
    TSM_REFLECTED = 11
    TSM_NORMAL = 12
    TSM_BACK_INPUT = 13              # the back metric while the front faces are captured
    GLOW_POSITION = 14
    GLOW_POWER = 15
    GLOW_NORMAL = 16
    GBUFFER_POSITION = 17            # the deferred pass's G-buffer
    GBUFFER_NORMAL = 18
    GBUFFER_ALBEDO = 19
    GBUFFER_SPECULAR = 20
    GBUFFER_START = 21
    RSM_POSITION = 22                # the reflective shadow maps (passes/rsm.py)
    RSM_NORMAL = 23
    RSM_POWER = 24
    SH_ATLAS = 28                    # the cube atlas the SH projection reads (alone)
    # the resolve pass runs alone, after a tile's forward pass (which binds its own again
    # at the next tile): the forward attachments and the dome's image reuse low units
    RESOLVE_COLOR = 0
    RESOLVE_DIRECT = 1
    RESOLVE_TRANSLUCENCY = 2
    RESOLVE_NORMAL = 3
    RESOLVE_AUX = 4
    DOME_TEXTURE = 5
# moderngl keeps its last unit (31 on GL's 32 per stage) for its own texture uploads and
# mip builds: no binding may use it.
SCRATCH_UNIT = 31


class Ubo(IntEnum):
    """Uniform-block bindings."""
    SH_COEFFICIENTS = 1
    PRIM_TABLE = 2


class Ssbo(IntEnum):
    """Shader-storage-buffer bindings."""
    INSTANCES = 0
    GLOW_POSITIONS = 1
    GLOW_NORMALS = 2
    GLOW_OUT = 3
    SH_OUT = 4
    GLOW_COMBINED = 5


class Image(IntEnum):
    """Image units (compute)."""
    MIP_SRC = 0
    MIP_DST = 1


# Constants the shaders and Python must agree on (world units where they are lengths).
SHADOW_FAR_METRIC = 1.0e30          # cleared shadow texels: no caster
NO_BACK_FACE = -1.0e30              # cleared capture back-metric texels: no back face
NO_BACK_FACE_TEST = -1.0e29         # ... compared against this (half-way in magnitude)
TSM_BLOCK = 3                       # gather block side in texels at every level
TSM_GLOW_GROUP = 64                 # compute work-group size of the vertex gather
BOX_MIP_GROUP = 8                   # compute work-group side of the box mips
SH_BLOCK_VEC4S = MAX_LIGHTS * SH_COEFFICIENT_COUNT   # one prim's SH block, std140 vec4s
SH_BLOCK_BYTES = SH_BLOCK_VEC4S * 16

CONSTANTS: dict[str, object] = {
    "MAX_LIGHTS": MAX_LIGHTS, "MAX_SHADOW_TILES": MAX_SHADOW_TILES,
    "MAX_TSM_LIGHTS": MAX_TSM_SLOTS, "SH_COEFFICIENT_COUNT": SH_COEFFICIENT_COUNT,
    "SHADOW_FAR_METRIC": SHADOW_FAR_METRIC, "NO_BACK_FACE": NO_BACK_FACE,
    "NO_BACK_FACE_TEST": NO_BACK_FACE_TEST, "TSM_BLOCK": TSM_BLOCK,
    "TSM_GLOW_GROUP": TSM_GLOW_GROUP, "BOX_MIP_GROUP": BOX_MIP_GROUP,
    "TEX_SLOTS": MATERIAL_TEXTURE_SLOTS, "SH_BLOCK_VEC4S": SH_BLOCK_VEC4S,
}


def glsl_defines() -> dict[str, object]:
    """``#define``s of every binding and shared constant (injected into every program)."""
    out: dict[str, object] = {}
    for prefix, table in (("UNIT", Unit), ("UBO", Ubo), ("SSBO", Ssbo), ("IMAGE", Image)):
        out.update({f"{prefix}_{name}": int(b) for name, b in table.__members__.items()})
    out.update(CONSTANTS)
    out.update(glsl_light_ids())
    return out
