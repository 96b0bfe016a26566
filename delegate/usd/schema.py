"""The JadeTranslucent shader node (DESIGN §3): Sdr registration and its defaults.

:func:`register_jade_translucent` runs on first use (the material reader asks for the
node's defaults when a material has a JadeTranslucent shader); call it to have the node in
Sdr for other tools. Not at import: opening the definition costs ~50 ms of every
``hdjade record`` start-up, and a stage without the shader never needs it. The
definition lives in ``schema/jade_translucent.usda``; its ``info:glsl:sourceAsset`` is a
path relative to that file (``glsl/include/jade_translucent.glsl`` of the package), which
Sdr resolves at registration. The input names are product API and fixed.
"""

from __future__ import annotations

import logging
from pathlib import Path

from pxr import Usd, UsdShade

log = logging.getLogger("hdjade.usd")

JADE_TRANSLUCENT_ID = "JadeTranslucent"
JADE_RENDER_CONTEXT = "jade"
DEFINITION_FILE = Path(__file__).resolve().parent / "schema" / "jade_translucent.usda"
INPUT_NAMES = ("sigmaS", "sigmaA", "ior", "diffuseColor", "colorSource")
COLOR_SOURCES = ("medium", "diffuseColor")   # inputs:colorSource tokens
# UsdPreviewSurface input → (PreviewSurfaceData field, kind): the UsdPreviewSurface reader
# (material.py) and the ND_UsdPreviewSurface one (mtlx_surface.py)
PREVIEW_INPUTS = {"diffuseColor": ("diffuse_color", "color"),
                  "emissiveColor": ("emissive_color", "color"),
                  "specularColor": ("specular_color", "color"),
                  "useSpecularWorkflow": ("use_specular_workflow", "bool"),
                  "metallic": ("metallic", "float"), "roughness": ("roughness", "float"),
                  "opacity": ("opacity", "float"), "ior": ("ior", "float"),
                  "opacityThreshold": ("opacity_threshold", "float")}


def register_jade_translucent() -> bool:
    """Add the node to the Sdr registry (idempotent). Returns True when registered."""
    from pxr import Sdr
    registry = Sdr.Registry()
    if JADE_TRANSLUCENT_ID in registry.GetShaderNodeIdentifiers():
        return True
    stage = Usd.Stage.Open(str(DEFINITION_FILE))
    shader = UsdShade.Shader(stage.GetPrimAtPath(f"/{JADE_TRANSLUCENT_ID}"))
    for result in UsdShade.ShaderDefUtils.GetDiscoveryResults(shader, str(DEFINITION_FILE)):
        registry.AddDiscoveryResult(result)
    ok = registry.GetShaderNodeByIdentifier(JADE_TRANSLUCENT_ID) is not None
    if not ok:
        log.error("could not register %s from %s", JADE_TRANSLUCENT_ID, DEFINITION_FILE)
    return ok


def jade_node():
    """The registered Sdr node (registers it first if needed)."""
    from pxr import Sdr
    register_jade_translucent()
    return Sdr.Registry().GetShaderNodeByIdentifier(JADE_TRANSLUCENT_ID)


def jade_defaults() -> dict:
    """Input name → default value, read from the Sdr definition (not duplicated here)."""
    node = jade_node()
    return {name: node.GetShaderInput(name).GetDefaultValue() for name in INPUT_NAMES}
