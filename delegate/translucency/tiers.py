"""The translucency tiers, cheapest first. A tier is one entry here plus, where it shades
differently, its term's shader include (``terms.py``). What each entry says:

* ``term``    — the per-light GLSL term its prims are drawn with (None: the light loop's
  default — the translucent shadow map for distant lights, ``banterle`` for the others);
* ``glow``    — its prims enter the translucent-shadow-map capture (distant lights) and
  the SH accumulation (local lights): the passes that cost per light change;
* ``vertex``  — the glow is gathered at the vertices, with its bounce (tsm_vertex_glow);
* ``cost``    — what a frame pays for it (the README's table of the plan).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tier:
    name: str
    rank: int
    glow: bool
    vertex: bool
    term: str | None
    cost: str


TIERS: dict[str, Tier] = {t.name: t for t in (
    Tier("opaque", 0, False, False, None,
         "nothing beyond the surface term (the medium's own reflectance)"),
    Tier("transmission", 1, False, False, "transmission",
         "one shadow-map tap per light in the forward pass; no pass of its own"),
    Tier("walk", 2, True, False, None,
         "its share of the capture; the gather walk per sample, every frame"),
    Tier("vertex", 3, True, True, None,
         "its share of the capture; the walk per vertex (and the bounce) when the light, "
         "the prim or its material change, nothing when only the camera moves"),
)}


def tier_names() -> tuple[str, ...]:
    return tuple(sorted(TIERS, key=lambda n: TIERS[n].rank))
