"""The translucency tiers, cheapest first (GL-free). A tier is one entry here plus, where it
shades with a term of its own, that term's shader include (``terms.py``); the planner, the
estimates and the forward pass's routing read the entry.
What an entry drives: docs/design.md § delegate/translucency/tiers.py.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Tier:
    name: str
    rank: int
    glow: bool
    vertex: bool
    route: str
    cost: str
    term: str | None = None
    missed: Callable | None = None
    available: Callable = lambda settings, captured: True

    @property
    def estimated(self) -> bool:
        return self.missed is not None


def _vertex_available(settings, captured: bool) -> bool:
    return settings.translucency_model == "tsm" and captured and \
        settings.tsm_vertex_glow != "off"


TIERS: dict[str, Tier] = {t.name: t for t in (
    Tier("opaque", 0, False, False, "light_loop",
         "nothing beyond the surface term (the medium's own reflectance)",
         missed=lambda glow, spread: glow),
    Tier("transmission", 1, False, False, "term",
         "one shadow-map tap per light in the forward pass; no pass of its own",
         term="transmission", missed=lambda glow, spread: glow * spread),
    Tier("walk", 2, True, False, "light_loop",
         "its share of the capture; the gather walk per sample, every frame"),
    Tier("vertex", 3, True, True, "vertex",
         "its share of the capture; the walk per vertex (and the bounce) when the light, "
         "the prim or its material change, nothing when only the camera moves",
         available=_vertex_available),
)}
CHEAPEST = min(TIERS.values(), key=lambda t: t.rank)


def tier_names() -> tuple[str, ...]:
    return tuple(sorted(TIERS, key=lambda n: TIERS[n].rank))


def estimated_tiers() -> tuple[Tier, ...]:
    return tuple(TIERS[n] for n in tier_names() if TIERS[n].estimated)


def glow_tiers() -> tuple[Tier, ...]:
    return tuple(TIERS[n] for n in tier_names() if TIERS[n].glow)
