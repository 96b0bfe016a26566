"""Registry of the forward pass's per-light translucency terms (tiers.py says which tier
uses which).

A term is one GLSL function in one include file,
``vec3 f(int light, SurfacePoint sp, vec3 to_light, float thickness)`` (outgoing radiance
of light ``light``'s translucency at ``sp``); the shader loader includes every entry's file
(``terms_glsl``) and the forward pass ``#define``s ``TRANSLUCENCY_TERM`` to the selected
function. Adding a model is one include and one entry below, naming the numpy twins of its
math (``twins``: module → functions; a test checks each exists and the term compiles).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import SettingsError


@dataclass(frozen=True)
class TranslucencyTerm:
    name: str
    include: str          # under glsl/
    function: str         # GLSL function name
    twins: dict             # module → names of the numpy twins of its math (GL-free)


TERMS: dict[str, TranslucencyTerm] = {t.name: t for t in (
    TranslucencyTerm("banterle", "include/translucency_banterle.glsl", "translucency_banterle",
                     {"delegate.shading.sh": ("sh_irradiance",),
                      "delegate.shading.optics": ("refract_light",),
                      "delegate.shading.attenuation": ("thickness_attenuation",)}),
    # the light that crosses the prim straight through, exiting where it is seen (no
    # lateral transport, no extra pass): the transmission tier
    TranslucencyTerm("transmission", "include/translucency_transmission.glsl",
                     "translucency_transmission",
                     {"delegate.shading.medium": ("medium_albedo",),
                      "delegate.translucency.plan": ("slab_factors",)}),
)}
DEFAULT_TERM = "banterle"


def term_for(settings) -> str:
    """The term these settings select for prims the plan gives the SH accumulation."""
    return DEFAULT_TERM


def terms_glsl() -> str:
    """``generated/translucency_terms.glsl``: every term's include."""
    return "".join(f'#include "{t.include}"\n' for t in TERMS.values())


def term_defines(name: str) -> dict[str, str]:
    term = TERMS.get(name)
    if term is None:
        raise SettingsError(f"unknown translucency term {name!r} (known: {', '.join(TERMS)})")
    return {"TRANSLUCENCY_TERM": term.function}
