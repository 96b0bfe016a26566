"""Which lights the translucent-shadow-map capture serves, and in which slot (GL-free)."""

from __future__ import annotations

from ..lighting.kinds import kind_of

MAX_TSM_SLOTS = 4             # capture slots (one atlas tile each)


def tsm_lights(layout) -> list[int]:
    """Indices of the layout's lights the capture serves: directional lights (the camera
    light included), shadowed or not — a shadowless light's entries are every surface
    facing it that no other translucent surface hides (the capture's own depth test)."""
    return [i for i, light in enumerate(layout.lights)
            if kind_of(light).directional][:MAX_TSM_SLOTS]
