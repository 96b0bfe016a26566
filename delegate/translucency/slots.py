"""Which lights the translucent-shadow-map capture serves, and in which slot (GL-free)."""

from __future__ import annotations

from ..lighting.kinds import kind_of
from ..lighting.layout import MAX_LIGHTS

MAX_TSM_SLOTS = MAX_LIGHTS    # capture slots (one atlas tile each): every shaded light


def tsm_lights(layout) -> list[int]:
    """Indices of the layout's lights the capture serves: every shaded light — directional
    ones (the camera light included) orthographically, local ones in perspective —
    shadowed or not: a shadowless light's entries are every surface facing it that no
    other translucent surface hides (the capture's own depth test)."""
    return [i for i, light in enumerate(layout.lights)
            if not kind_of(light).ambient][:MAX_TSM_SLOTS]
